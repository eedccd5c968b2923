// Lens prescription files: pbrt, Kolb/CS348b "axpos" and ISET tables, Zemax .zmx, and JSON
// (lensrender's own and ISET3d's) (../shared/DESIGN.md §3, lenses/FORMAT.md). All lengths
// in millimetres.
#pragma once
#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "lens/glass.h"

namespace lr {

enum class LensFileFormat { Auto, Pbrt, Axpos, Iset, Zemax, Json, IsetJson };

// One row of a prescription, normalised to pbrt's meaning whatever the file's format.
struct LensSurfaceSpec {
  double radius_mm = 0;              // signed: > 0 centre of curvature toward the film; 0 flat
  double thickness_mm = 0;           // axial distance to the next surface toward the film
  double ior = 1;                    // refractive index (d line) of the medium behind (film side)
  double aperture_diameter_mm = 0;   // clear aperture; on the stop row the fully open stop
  std::optional<double> abbe_number; // optional 5th column, V_d
  // A named catalogue glass behind the surface (lens/glass.h; e.g. a Zemax GLAS row): it
  // gives n(λ), and `ior` is its index at the d line.
  std::optional<CatalogueGlass> glass;
  bool is_stop = false;
  int source_line = 0;               // 1-based line in the file, for messages
  // Aspheric shape (surface.h): sag = c r^2 / (1 + sqrt(1 - (1 + k) c^2 r^2)) + A2 r^2 + ... + A16 r^16.
  double conic = 0;                                // k; 0 = sphere
  std::array<double, 8> asphere_coefficients{};   // A2, A4, ..., A16 (mm^(1-2i)); all 0 = no polynomial
  std::string glass_name;                          // catalogue glass of the medium behind ("" if given by index)
};

struct LensPrescription {
  std::string path;                   // as given (for messages)
  std::string name;                   // file name without directories and ".dat"
  LensFileFormat format = LensFileFormat::Pbrt;  // the format detected or requested
  std::optional<double> nominal_focal_length_mm;  // ISET's leading number
  std::vector<std::string> comments;  // '#' comment lines, without the '#'
  std::vector<LensSurfaceSpec> surfaces;  // front (scene side) to back (film side)
  int stop_index = -1;
  std::vector<std::string> skipped;   // keywords the reader skipped as harmless ("line 12: COAT"), for --verbose
};

// The format named as `--lens-format` takes it: "pbrt", "axpos", "iset", "zemax", "json";
// anything else (the CLI only lets "auto" through) is Auto.
LensFileFormat lens_file_format_from_name(std::string_view name);

// Parses and validates; throws InputError("path:line:col: ...") on any problem.
LensPrescription parse_lens_text(std::string_view text, const std::string& path,
                                 LensFileFormat format = LensFileFormat::Auto);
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
// Folder of the shipped lenses (LENSRENDER_LENS_DIR, next to the executable, or the source tree).
std::string shipped_lens_directory();

}  // namespace lr
