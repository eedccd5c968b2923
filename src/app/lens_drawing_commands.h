// `lensrender lens draw|plot`: pictures of a lens and charts of its imaging (issue 5).
#pragma once
#include "app/cli_fwd.h"

namespace lr {

// Adds `draw` (cross-section with ray fans, or the 3D view of surface hits, as SVG) and
// `plot` (vignetting, distortion or focus chart, as SVG + CSV) under the `lens`
// subcommand that add_lens_commands returns. Bad input throws InputError from the callbacks.
void add_lens_drawing_commands(CLI::App& lens_subcommand);

}  // namespace lr
