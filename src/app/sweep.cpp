#include "app/sweep.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <set>

#include "core/error.h"

namespace lr {
namespace {

std::string trim(const std::string& s) {
  const auto first = s.find_first_not_of(" \t");
  if (first == std::string::npos) return {};
  const auto last = s.find_last_not_of(" \t");
  return s.substr(first, last - first + 1);
}

// "inf" (or "infinity") is +infinity, for the value check to accept (--focus) or refuse.
double parse_number(const std::string& option, const std::string& token_in, const std::string& spec, bool infinity) {
  const std::string token = trim(token_in);
  if (token.empty()) throw InputError::for_option(option, "empty value in " + quote_input(spec));
  if (infinity && (token == "inf" || token == "infinity")) return std::numeric_limits<double>::infinity();
  double value = 0;
  const char* begin = token.data();
  const char* end = token.data() + token.size();
  if (*begin == '+') ++begin;  // from_chars does not take a leading '+'
  const auto [ptr, ec] = std::from_chars(begin, end, value);
  if (ec != std::errc() || ptr != end || !std::isfinite(value))
    throw InputError::for_option(option, quote_input(token) + " is not a number (in " + quote_input(spec) + ")");
  return value;
}

}  // namespace

void check_sweep_value_positive(const std::string& option, double value) {
  if (!(value > 0) || std::isinf(value))
    throw InputError::for_option(option, "values must be positive numbers (got " + format_distinct_values({value})[0] + ")");
}

void check_sweep_value_distance(const std::string& option, double value) {
  if (!(value > 0)) throw InputError::for_option(option, "values must be positive (got " + format_distinct_values({value})[0] + ")");
}

std::vector<double> parse_sweep_spec(const std::string& option, const std::string& spec_in, SweepValueCheck check) {
  const std::string spec = trim(spec_in);
  if (spec.empty()) throw InputError::for_option(option, "empty value (expected a number, a list a,b,c or start:stop:count)");

  std::vector<double> values;
  if (spec.find(':') != std::string::npos) {
    std::vector<std::string> parts;
    size_t start = 0;
    for (size_t colon; (colon = spec.find(':', start)) != std::string::npos; start = colon + 1)
      parts.push_back(spec.substr(start, colon - start));
    parts.push_back(spec.substr(start));
    if (parts.size() != 3)
      throw InputError::for_option(option, "a range is start:stop:count, got " + quote_input(spec));
    const double first = parse_number(option, parts[0], spec, false);
    const double last = parse_number(option, parts[1], spec, false);
    const std::string count_text = trim(parts[2]);
    long long count = 0;
    const auto [ptr, ec] = std::from_chars(count_text.data(), count_text.data() + count_text.size(), count);
    if (count_text.empty() || ec != std::errc() || ptr != count_text.data() + count_text.size())
      throw InputError::for_option(option, "the count in " + quote_input(spec) + " must be a whole number");
    if (count <= 0)
      throw InputError::for_option(option, "the count in " + quote_input(spec) + " must be at least 2 (got " +
                                               quote_input(count_text) + ")");
    if (count == 1) throw InputError::for_option(option, "a range of count 1 in " + quote_input(spec) + " is ambiguous; give the single value instead");
    if (count > kMaxSeriesImages)
      throw InputError::for_option(option, "a range of " + std::to_string(count) + " values is more than a series may have (" +
                                               std::to_string(kMaxSeriesImages) + " images)");
    if (!(first < last))
      throw InputError::for_option(option, "range " + quote_input(spec) + " is " + (first > last ? "reversed" : "empty") +
                                               " (start must be below stop)");
    for (int i = 0; i < count; ++i) {
      // Interpolate from both ends so that the last value is exactly `last`.
      const double t = double(i) / double(count - 1);
      values.push_back((1 - t) * first + t * last);
    }
  } else {
    size_t start = 0;
    for (;;) {
      const size_t comma = spec.find(',', start);
      values.push_back(parse_number(option, spec.substr(start, comma == std::string::npos ? std::string::npos : comma - start),
                                    spec, true));
      if (comma == std::string::npos) break;
      start = comma + 1;
      if (values.size() >= size_t(kMaxSeriesImages))
        throw InputError::for_option(option, "a list of more than " + std::to_string(kMaxSeriesImages) +
                                                 " values is more than a series may have");
    }
  }

  std::set<double> seen;
  for (const double v : values) {
    check(option, v);
    if (!seen.insert(v).second)
      throw InputError::for_option(option, "value " + format_distinct_values({v})[0] + " appears twice in " + quote_input(spec));
  }
  return values;
}

std::vector<std::string> format_distinct_values(const std::vector<double>& values) {
  std::vector<std::string> out(values.size());
  for (int precision = 4; precision <= 17; ++precision) {
    std::set<std::string> distinct;
    for (size_t i = 0; i < values.size(); ++i) {
      char buffer[64];
      std::snprintf(buffer, sizeof buffer, "%.*g", precision, values[i]);
      out[i] = buffer;
      distinct.insert(out[i]);
    }
    if (distinct.size() == values.size()) break;
  }
  return out;
}

std::optional<double> SweepPoint::value(std::string_view option) const {
  for (const auto& [name, v] : values)
    if (name == option) return v;
  return std::nullopt;
}

std::vector<SweepPoint> make_sweep_grid(const std::vector<SweepAxis>& axes) {
  // The size first: two axes of 1000 values each would be a million images.
  uint64_t images = 1;
  for (const SweepAxis& axis : axes) {
    LR_CHECK(!axis.values.empty());
    images *= axis.values.size();  // each axis has at most kMaxSeriesImages values: no overflow for a few axes
    if (images > uint64_t(kMaxSeriesImages))
      throw InputError::for_option(axis.option, "the series would have " + std::to_string(images) +
                                                    " images or more; a series may have at most " +
                                                    std::to_string(kMaxSeriesImages));
  }
  std::vector<SweepPoint> points(1);
  for (const SweepAxis& axis : axes) {
    const std::vector<std::string> labels = format_distinct_values(axis.values);
    std::vector<SweepPoint> next;
    next.reserve(points.size() * axis.values.size());
    for (const SweepPoint& base : points) {
      for (size_t i = 0; i < axis.values.size(); ++i) {
        SweepPoint p = base;
        p.values.emplace_back(axis.option, axis.values[i]);
        if (axis.swept()) p.file_suffix += "_" + axis.name_tag + labels[i];
        next.push_back(std::move(p));
      }
    }
    points = std::move(next);
  }
  return points;
}

uint64_t total_camera_samples(uint64_t spp, uint64_t width_px, uint64_t height_px, uint64_t images) {
  uint64_t total = 0;
  if (__builtin_mul_overflow(spp, width_px, &total) || __builtin_mul_overflow(total, height_px, &total) ||
      __builtin_mul_overflow(total, images, &total))
    throw InputError::for_option("--spp", "spp x pixels x images (" + std::to_string(spp) + " x " +
                                              std::to_string(width_px) + " x " + std::to_string(height_px) + " x " +
                                              std::to_string(images) + ") does not fit in 64 bits");
  return total;
}

}  // namespace lr
