// Fuzz target: a `--config` TOML file as main() reads it (the render options, the strict
// TOML checks), then the option values the render command parses before it loads
// anything: the sweep specifications and the series grid. A CLI11 ParseError or an
// InputError is a refused input (exit 2); anything else escaping is a finding.
#include <cstdint>
#include <memory>
#include <sstream>
#include <string>

#include <CLI/CLI.hpp>

#include "app/config_file.h"
#include "app/options.h"
#include "app/sweep.h"
#include "core/error.h"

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
  } catch (const CLI::ParseError&) {
  } catch (const InputError&) {
  }
  return 0;
}
