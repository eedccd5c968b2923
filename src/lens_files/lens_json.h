// JSON lens files (lenses/FORMAT.md "JSON"): lensrender's own format, which holds everything
// a prescription has (written by `lensrender lens convert`, read back losslessly), and
// ISET3d's JSON lenses (a "surfaces" array with radius, thickness, ior, semi_aperture).
#pragma once
#include <string>
#include <string_view>

#include "optics/prescription.h"

namespace lr {

// Parses either dialect (lensrender's files carry "format": "lensrender-lens"). Throws
// InputError naming the file, the line and the JSON path of the offending value.
LensPrescription parse_lens_json(std::string_view text, const std::string& path);

// lensrender's JSON for the prescription: parse_lens_json(write_lens_json(p)) gives p back
// (every number written with enough digits to read back bit for bit).
std::string write_lens_json(const LensPrescription& lens);

}  // namespace lr
