// Lens prescription files: which reader a file goes to (pbrt, Kolb/CS348b "axpos" and ISET
// tables, Zemax .zmx, and JSON, lensrender's own and ISET3d's: ../shared/DESIGN.md §3,
// lenses/FORMAT.md), shipped lenses by name, and the format names. All lengths in millimetres.
#pragma once
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "optics/prescription.h"

namespace lr {

// The format named as `--lens-format` takes it: "pbrt", "axpos", "iset", "zemax", "json";
// anything else (the CLI only lets "auto" through) is Auto.
LensFileFormat lens_file_format_from_name(std::string_view name);

// Reads the file; Auto picks the format by extension (.zmx: Zemax, .json: JSON, anything
// else: the tables, detected as above).
LensPrescription load_lens_file(const std::string& path, LensFileFormat format = LensFileFormat::Auto);
// What load_lens_file does with the file's bytes: the format named, or by `path`'s
// extension (.zmx, .json), else the table formats.
LensPrescription parse_lens_file_bytes(std::string_view bytes, const std::string& path,
                                       LensFileFormat format = LensFileFormat::Auto);
// The film distance the file itself sets, the default where no --film is given: for a .zmx
// the distance from the last lens surface to the image surface (its DISZ, the last row's
// thickness), where > 0. Other formats set none (their last thickness, where not 0, is
// information only: lenses/FORMAT.md), nor does a lens converted to JSON.
std::optional<double> file_film_distance_mm(const LensPrescription& lens);
// Name of the format for messages and `lens info`: "pbrt", "axpos", "iset", "zemax", "json", "iset-json".
const char* lens_file_format_name(LensFileFormat format);

// `--lens NAME`: an existing path is used as is; otherwise NAME is looked up among the
// shipped lenses ("dgauss", "dgauss.dat", "dgauss.50mm"). Throws InputError naming the
// option when nothing matches.
std::string resolve_lens_path(const std::string& name_or_path);

}  // namespace lr
