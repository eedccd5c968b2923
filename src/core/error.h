// Errors in user data versus bugs (../shared/DESIGN.md §2).
//  - Bad input (lens files, scenes, textures, options) throws InputError; `main` prints
//    what() ("path:line:col: message" or "--option: message") and exits 2.
//  - Broken invariants hit LR_CHECK, which aborts with the source location.
#pragma once
#include <stdexcept>
#include <string>
#include <string_view>

namespace lr {

// A position in a user's file; line and column are 1-based, 0 = unknown.
struct FileLoc {
  std::string path;
  int line = 0;
  int column = 0;
  std::string to_string() const;  // "path", "path:line" or "path:line:col"
};

class InputError : public std::runtime_error {
 public:
  InputError(FileLoc loc, const std::string& message);
  // For a command-line option: formats as "--option: message".
  static InputError for_option(const std::string& option, const std::string& message);
  const FileLoc& location() const { return m_loc; }
  const std::string& message() const { return m_message; }

 private:
  InputError(const std::string& full, FileLoc loc, std::string message);
  FileLoc m_loc;
  std::string m_message;
};

[[noreturn]] void check_failed(const char* expr, const char* file, int line);

// Length of the well-formed UTF-8 sequence at text[i] (RFC 3629: no overlong forms, no
// surrogates, at most U+10FFFF), 0 if it is not one (an ASCII byte included).
size_t utf8_sequence_length(std::string_view text, size_t i);

// A piece of user input for a message, in single quotes: bytes that are not printable
// UTF-8 (control characters, escape sequences, invalid or binary bytes) as \xNN, and cut
// to about max_chars characters with "..." and the full length, so that a 1 MB line or
// raw binary never reaches the terminal.
std::string quote_input(std::string_view text, size_t max_chars = 60);
// A whole message for the terminal, one line: the same escaping (tabs kept, a newline
// inside as \x0a, so that no input can start a line of its own; trailing newlines
// dropped), cut to max_chars. `main` and every warning pass what they print through this.
std::string printable_message(std::string_view text, size_t max_chars = 2000);
// A command's whole output for the terminal (`lens info`, which echoes a lens file's name,
// comments and glass names): the same escaping, newlines and tabs kept, nothing cut.
std::string printable_text(std::string_view text);
// A piece of user input inside a line of output or a metadata value (a file name, a lens
// name, a comment, a job id): the same escaping, a newline as \x0a (tabs kept), nothing
// cut, no quotes.
std::string printable_inline(std::string_view text);

}  // namespace lr

#define LR_CHECK(expr) ((expr) ? (void)0 : ::lr::check_failed(#expr, __FILE__, __LINE__))
