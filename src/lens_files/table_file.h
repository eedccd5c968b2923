// Reader for the three table formats of lenses/FORMAT.md: pbrt, Kolb/CS348b "axpos" and
// ISET (the leading focal length), one row of numbers per surface.
#pragma once
#include <string>
#include <string_view>

#include "optics/prescription.h"

namespace lr {

// Parses and validates; throws InputError("path:line:col: ...") on any problem. Auto tells
// the three formats apart by their rows (lenses/FORMAT.md).
LensPrescription parse_lens_text(std::string_view text, const std::string& path,
                                 LensFileFormat format = LensFileFormat::Auto);

}  // namespace lr
