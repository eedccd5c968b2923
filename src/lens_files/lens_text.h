// Text encodings of lens files (lenses/FORMAT.md "Encodings"): every string a reader keeps
// (comments, names) is valid UTF-8, so that `lens convert` can always write it as JSON
// (issue 25: a Latin-1 comment was accepted, then refused by the JSON writer).
#pragma once
#include <cstdint>
#include <string>
#include <string_view>

namespace lr {

// Strict UTF-8 (RFC 3629): no overlong forms, no surrogates (U+D800..U+DFFF), nothing
// beyond U+10FFFF. nlohmann's writer holds strings to the same rule.
bool is_valid_utf8(std::string_view s);

// Appends code point cp as UTF-8; a surrogate (which UTF-8 cannot hold) becomes U+FFFD.
void append_utf8(std::string& out, uint32_t cp);

// The bytes as UTF-8: unchanged when valid, else read as ISO-8859-1 (one code point per
// byte), the encoding of older Windows ("ANSI") lens files.
std::string utf8_or_latin1(std::string_view bytes);

}  // namespace lr
