// Sweeps in one run (issue 5): `--film 36.15,36.36,36.60`, `--film 36.0:36.8:9`,
// `--aperture 17.1,8.55`, `--fstop 2,2.8,4`, `--focus 1,2,4,8`. The specified axes form a
// grid; every grid point is one image, named by the swept values.
#pragma once
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace lr {

// Checks one value of a sweep; throws InputError::for_option(option, ...) when it is out of range.
using SweepValueCheck = void (*)(const std::string& option, double value);
// The default check: finite and > 0.
void check_sweep_value_positive(const std::string& option, double value);
// A distance (--focus): > 0, infinity included.
void check_sweep_value_distance(const std::string& option, double value);

// Parses one specification: a number, a comma-separated list, or start:stop:count
// (count >= 2 evenly spaced values from start to stop inclusive, start < stop).
// Every value must be finite and pass `check`, and no value may repeat. Throws
// InputError::for_option(option, ...) for an empty, non-numeric, reversed or zero-count spec.
// A series has at most kMaxSeriesImages images (a range or list beyond it, or a grid of
// axes whose product exceeds it, is an error). A list may hold "inf" where `check`
// accepts it (check_sweep_value_distance, --focus); range ends are always finite.
inline constexpr int kMaxSeriesImages = 10000;
std::vector<double> parse_sweep_spec(const std::string& option, const std::string& spec,
                                     SweepValueCheck check = check_sweep_value_positive);

// One swept quantity, e.g. {"--film", "film", {36.15, 36.36}}.
struct SweepAxis {
  std::string option;      // "--film"
  std::string name_tag;    // in file names: "film", "ap", "f", "focus"
  std::vector<double> values;
  bool swept() const { return values.size() > 1; }
};

// One grid point: the value of every axis given (swept or single), by option.
struct SweepPoint {
  std::vector<std::pair<std::string, double>> values;  // {"--film", 36.36}, in axis order
  std::string file_suffix;  // "_film36.36_ap17.1"; empty when nothing is swept
  // The value of `option` ("--film") at this point; nullopt when that option was not given.
  std::optional<double> value(std::string_view option) const;
};

// Cartesian product of the axes, the first axis outermost. An empty axis list gives one
// point with nothing set.
// Throws InputError naming the axis whose values make the grid larger than kMaxSeriesImages.
std::vector<SweepPoint> make_sweep_grid(const std::vector<SweepAxis>& axes);

// Camera samples of a run, spp x width x height x images; throws InputError naming --spp
// when that overflows 64 bits.
uint64_t total_camera_samples(uint64_t spp, uint64_t width_px, uint64_t height_px, uint64_t images);

// Shortest "%g" rendering (at least 4 significant digits, more when needed) that keeps
// every value of the list distinct, so file names never collide.
std::vector<std::string> format_distinct_values(const std::vector<double>& values);

}  // namespace lr
