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

void check_failed(const char* expr, const char* file, int line) {
  std::fprintf(stderr, "%s:%d: internal error: check failed: %s\n", file, line, expr);
  std::abort();
}

}  // namespace lr
