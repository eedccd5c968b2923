// `lensrender lens info|focus|list|...`: the lens tools.
#pragma once
#include <string>

#include "app/cli_fwd.h"

#include "app/lens_tool_options.h"
#include "optics/lens_system.h"

namespace lr {

// Adds the `lens` subcommand tree (info, focus, list) to `app` and returns the `lens`
// subcommand, so that other tool families (draw, plot) can add theirs. Each tool runs from
// its CLI11 callback and throws InputError for bad input (main prints it and exits 2).
CLI::App* add_lens_commands(CLI::App& app);

// What `lens info --json` prints for `lens`, opened by make_tool_lens with `options` (their
// --film and --wavelength), with the field survey of `field_rays` rays per point (0: none)
// over a film of diagonal film_diag_mm. Throws InputError naming the option as the command.
std::string lens_info_json(const LensSystem& lens, const LensToolOptions& options, double film_diag_mm, int field_rays);

}  // namespace lr
