#include "core/error.h"

#include <cstdio>
#include <cstdlib>

namespace lr {

std::string FileLoc::to_string() const {
  std::string s = path;
  if (line > 0) {
    s += ":" + std::to_string(line);
    if (column > 0) s += ":" + std::to_string(column);
  }
  return s;
}

InputError::InputError(FileLoc loc, const std::string& message)
    : InputError(loc.to_string() + ": " + message, loc, message) {}

InputError::InputError(const std::string& full, FileLoc loc, std::string message)
    : std::runtime_error(full), m_loc(std::move(loc)), m_message(std::move(message)) {}

InputError InputError::for_option(const std::string& option, const std::string& message) {
  return InputError(FileLoc{option, 0, 0}, message);
}

size_t utf8_sequence_length(std::string_view text, size_t i) {
  const auto byte = [&](size_t k) { return static_cast<unsigned char>(text[k]); };
  const unsigned char c = byte(i);
  size_t n = 0;
  unsigned char lo = 0x80, hi = 0xbf;  // range of the second byte
  if (c >= 0xc2 && c <= 0xdf) n = 2;
  else if (c == 0xe0) n = 3, lo = 0xa0;
  else if (c >= 0xe1 && c <= 0xec) n = 3;
  else if (c == 0xed) n = 3, hi = 0x9f;
  else if (c >= 0xee && c <= 0xef) n = 3;
  else if (c == 0xf0) n = 4, lo = 0x90;
  else if (c >= 0xf1 && c <= 0xf3) n = 4;
  else if (c == 0xf4) n = 4, hi = 0x8f;
  else return 0;
  if (i + n > text.size()) return 0;
  if (byte(i + 1) < lo || byte(i + 1) > hi) return 0;
  for (size_t k = 2; k < n; ++k)
    if (byte(i + k) < 0x80 || byte(i + k) > 0xbf) return 0;
  return n;
}

namespace {

// Code points that would act on the terminal or hide text: C1 controls (U+009B is CSI),
// zero-width and bidirectional formatting characters, the byte order mark.
bool is_invisible_or_control(std::string_view text, size_t i, size_t n) {
  unsigned cp = static_cast<unsigned char>(text[i]) & (0xff >> (n + 1));
  for (size_t k = 1; k < n; ++k) cp = cp << 6 | (static_cast<unsigned char>(text[i + k]) & 0x3f);
  return (cp >= 0x80 && cp <= 0x9f) || (cp >= 0x200b && cp <= 0x200f) || (cp >= 0x202a && cp <= 0x202e) ||
         (cp >= 0x2066 && cp <= 0x2069) || cp == 0xfeff;
}

// Which layout characters pass unescaped.
enum class Layout { None, Tabs, TabsAndNewlines };

// Appends text with unprintable bytes as \xNN until about max_chars characters are out;
// returns how many bytes of text it used.
size_t append_escaped(std::string& out, std::string_view text, size_t max_chars, Layout layout) {
  static const char* hex = "0123456789abcdef";
  size_t chars = 0, i = 0;
  while (i < text.size() && chars < max_chars) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if ((c >= 0x20 && c < 0x7f) || (layout != Layout::None && c == '\t') ||
        (layout == Layout::TabsAndNewlines && c == '\n')) {
      out += char(c);
      ++i;
    } else if (const size_t n = c >= 0x80 ? utf8_sequence_length(text, i) : 0;
               n > 0 && !is_invisible_or_control(text, i, n)) {
      out.append(text.substr(i, n));
      i += n;
    } else {
      out += "\\x";
      out += hex[c >> 4];
      out += hex[c & 15];
      ++i;
    }
    ++chars;
  }
  return i;
}

}  // namespace

std::string quote_input(std::string_view text, size_t max_chars) {
  std::string out = "'";
  const size_t used = append_escaped(out, text, max_chars, Layout::None);
  out += "'";
  if (used < text.size()) {
    out.insert(out.size() - 1, "...");
    out += " (" + std::to_string(text.size()) + " bytes)";
  }
  return out;
}

std::string printable_message(std::string_view text, size_t max_chars) {
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.remove_suffix(1);
  std::string out;
  const size_t used = append_escaped(out, text, max_chars, Layout::Tabs);
  if (used < text.size()) out += "... (message cut at " + std::to_string(max_chars) + " characters)";
  return out;
}

std::string printable_text(std::string_view text) {
  std::string out;
  append_escaped(out, text, text.size(), Layout::TabsAndNewlines);
  return out;
}

std::string printable_inline(std::string_view text) {
  std::string out;
  append_escaped(out, text, text.size(), Layout::Tabs);
  return out;
}

void check_failed(const char* expr, const char* file, int line) {
  std::fprintf(stderr, "%s:%d: internal error: check failed: %s\n", file, line, expr);
  std::abort();
}

}  // namespace lr
