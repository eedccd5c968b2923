// Test helpers for the messages of InputError.
#pragma once
#include <string>

#include "core/error.h"

namespace lr::test {

// The message of the InputError that `f` throws ("" if none; any other exception escapes).
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

inline bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

}  // namespace lr::test
