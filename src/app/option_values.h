// Small option values of the render command: numbers, vectors, WxH resolutions, and the
// shortest readable rendering of a number for messages and labels.
#pragma once
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/vec.h"

namespace lr {

std::vector<std::string> split(const std::string& s, char sep);
// A finite number with optional surrounding spaces and leading '+'; nullopt otherwise.
std::optional<double> to_double(const std::string& text);
// Exactly `count` comma-separated numbers, else InputError::for_option(option, "expected WHAT, ...").
std::vector<double> parse_numbers(const std::string& option, const std::string& text, size_t count, const std::string& what);
Vec3d parse_vec3(const std::string& option, const std::string& text);
// "WxH", each 1 to 32768 px; InputError naming --resolution otherwise.
std::pair<int, int> parse_resolution(const std::string& text);
// "%.*g": `precision` significant digits; "inf" / "-inf" for infinities.
std::string format_significant(double v, int precision = 6);

}  // namespace lr
