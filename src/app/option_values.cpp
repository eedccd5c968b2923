#include "app/option_values.h"

#include <charconv>
#include <cmath>
#include <cstdio>

#include "core/error.h"

namespace lr {

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> parts;
  size_t start = 0;
  for (size_t at; (at = s.find(sep, start)) != std::string::npos; start = at + 1) parts.push_back(s.substr(start, at - start));
  parts.push_back(s.substr(start));
  return parts;
}

std::optional<double> to_double(const std::string& text) {
  double v = 0;
  const char* b = text.data();
  const char* e = b + text.size();
  while (b < e && *b == ' ') ++b;
  while (e > b && e[-1] == ' ') --e;
  if (b < e && *b == '+') ++b;
  const auto [ptr, ec] = std::from_chars(b, e, v);
  if (b == e || ec != std::errc() || ptr != e || !std::isfinite(v)) return std::nullopt;
  return v;
}

std::vector<double> parse_numbers(const std::string& option, const std::string& text, size_t count, const std::string& what) {
  const auto parts = split(text, ',');
  std::vector<double> values;
  for (const auto& p : parts) {
    const auto v = to_double(p);
    if (!v) break;
    values.push_back(*v);
  }
  if (parts.size() != count || values.size() != count)
    throw InputError::for_option(option, "expected " + what + ", got " + quote_input(text));
  return values;
}

Vec3d parse_vec3(const std::string& option, const std::string& text) {
  const auto v = parse_numbers(option, text, 3, "x,y,z");
  return {v[0], v[1], v[2]};
}

std::pair<int, int> parse_resolution(const std::string& text) {
  const auto x = text.find_first_of("xX");
  int w = 0, h = 0;
  bool ok = x != std::string::npos;
  if (ok) {
    const auto [p1, e1] = std::from_chars(text.data(), text.data() + x, w);
    const auto [p2, e2] = std::from_chars(text.data() + x + 1, text.data() + text.size(), h);
    ok = e1 == std::errc() && p1 == text.data() + x && e2 == std::errc() && p2 == text.data() + text.size() && x > 0;
  }
  if (!ok) throw InputError::for_option("--resolution", "expected WxH in pixels, e.g. 640x426, got " + quote_input(text));
  if (w < 1 || h < 1 || w > 32768 || h > 32768)
    throw InputError::for_option("--resolution", "width and height must be 1 to 32768 px, got " + quote_input(text));
  return {w, h};
}

std::string format_significant(double v, int precision) {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*g", precision, v);
  return buffer;
}

}  // namespace lr
