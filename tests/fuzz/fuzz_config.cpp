// Fuzz target: a `--config` TOML file as main() reads it (the render options, the strict
// TOML checks), then the option values the render command parses before it loads
// anything: the sweep specifications and the series grid, and the iris the blade options
// describe (issue 25: a blade curvature in (0, 1e-155] aborted in Iris). A CLI11 ParseError
// or an InputError is a refused input (exit 2); anything else escaping is a finding.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdint>
#include <memory>
#include <sstream>
#include <string>

#include "app/config_file.h"
#include "app/options.h"
#include "app/sweep.h"
#include "core/error.h"
#include "optics/iris.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace lr;
  CLI::App app{"fuzz"};
  app.set_config("--config");
  app.allow_config_extras(CLI::config_extras_mode::error);
  app.config_formatter(std::make_shared<StrictTomlConfig>(app));
  RenderOptions options;
  add_render_options(app, options);
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  try {
    app.parse_from_stream(in);
    std::vector<SweepAxis> axes;
    if (options.film_mm) axes.push_back({"--film", "film", parse_sweep_spec("--film", *options.film_mm)});
    if (options.focus_m) axes.push_back({"--focus", "focus", parse_sweep_spec("--focus", *options.focus_m, check_sweep_value_distance)});
    if (options.aperture_mm) axes.push_back({"--aperture", "ap", parse_sweep_spec("--aperture", *options.aperture_mm)});
    if (options.f_number) axes.push_back({"--fstop", "f", parse_sweep_spec("--fstop", *options.f_number)});
    (void)make_sweep_grid(axes);
    // The first curvatures and rotations (a series may list thousands) on a 6-blade iris of
    // a 10 mm housing; the values' checks are the iris's (validate_iris_shape), as in the
    // render plan.
    const SweepValueCheck any = [](const std::string&, double) {};
    const std::vector<double> curvatures = options.blade_curvature
                                               ? parse_sweep_spec("--blade-curvature", *options.blade_curvature, any)
                                               : std::vector<double>{0};
    const std::vector<double> rotations = options.blade_rotation_deg
                                              ? parse_sweep_spec("--blade-rotation", *options.blade_rotation_deg, any)
                                              : std::vector<double>{0};
    for (size_t i = 0; i < std::min<size_t>(curvatures.size(), 4); ++i)
      for (size_t j = 0; j < std::min<size_t>(rotations.size(), 4); ++j)
        (void)Iris({.blades = 6, .rotation_deg = rotations[j], .curvature = curvatures[i]}, 10.0, 10.0);
  } catch (const CLI::ParseError&) {
  } catch (const InputError&) {
  }
  return 0;
}
