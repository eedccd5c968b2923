// JSON text by hand (no JSON library is among the dependencies): quoted strings and numbers.
#pragma once
#include <string>

namespace lr {

// A quoted JSON string with ", \ and control characters escaped.
std::string json_string(const std::string& s);
// JSON has no infinity or NaN: those become null. `digits` significant digits.
std::string json_number(double v, int digits = 10);

}  // namespace lr
