// Fuzz target: series specifications (`--film 36:37:5`, `--focus 1,2,inf` ...) as the
// render command parses them. The first byte picks the option (and whether inf is
// allowed, as for --focus); the rest is up to two specifications separated by a newline,
// each one axis of the grid.
#include <cstdint>
#include <string>
#include <string_view>

#include "app/sweep.h"
#include "core/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace lr;
  if (size == 0) return 0;
  static const char* options[] = {"--film", "--focus", "--aperture", "--fstop"};
  const std::string option = options[data[0] % 4];
  const std::string_view text(reinterpret_cast<const char*>(data) + 1, size - 1);
  const size_t newline = text.find('\n');
  try {
    std::vector<SweepAxis> axes;
    const SweepValueCheck check = option == "--focus" ? check_sweep_value_distance : check_sweep_value_positive;
    axes.push_back({option, "a", parse_sweep_spec(option, std::string(text.substr(0, newline)), check)});
    if (newline != std::string_view::npos)
      axes.push_back({"--aperture", "ap", parse_sweep_spec("--aperture", std::string(text.substr(newline + 1)))});
    const auto grid = make_sweep_grid(axes);
    (void)format_distinct_values(axes[0].values);
    (void)grid;
  } catch (const InputError&) {
  }
  return 0;
}
