// A lens prescription as every lens file reader produces it and LensSystem consumes it: the
// surfaces front (scene) to back (film), normalised to pbrt's meaning whatever the file's
// format (lenses/FORMAT.md). All lengths in millimetres.
#pragma once
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "optics/coating.h"
#include "optics/glass.h"
#include "optics/surface.h"

namespace lr {

enum class LensFileFormat { Auto, Pbrt, Axpos, Iset, Zemax, Json, IsetJson };

// One row of a prescription, normalised to pbrt's meaning whatever the file's format.
struct LensSurfaceSpec {
  double radius_mm = 0;              // signed: > 0 centre of curvature toward the film; 0 flat
  double thickness_mm = 0;           // axial distance to the next surface toward the film
  double ior = 1;                    // refractive index (d line) of the medium behind (film side)
  double aperture_diameter_mm = 0;   // clear aperture; on the stop row the fully open stop
  std::optional<double> abbe_number; // optional 5th column, V_d
  // A named catalogue glass behind the surface (optics/glass.h; e.g. a Zemax GLAS row): it
  // gives n(λ), and `ior` is its index at the d line.
  std::optional<CatalogueGlass> glass;
  bool is_stop = false;
  int source_line = 0;               // 1-based line in the file, for messages
  // Aspheric shape (surface.h): sag = c r^2 / (1 + sqrt(1 - (1 + k) c^2 r^2)) + A2 r^2 + ... + A16 r^16.
  double conic = 0;                                // k; 0 = sphere
  std::array<double, 8> asphere_coefficients{};   // A2, A4, ..., A16 (mm^(1-2i)); all 0 = no polynomial
  std::string glass_name;                          // catalogue glass of the medium behind ("" if given by index)
  // The surface's own coating (JSON "coating"); absent: the run's default (--coating) on an
  // air-glass surface, else bare. Matters only with lens reflections on.
  std::optional<Coating> coating;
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
  // What the reader ignored that might matter ("path:line:col: message"): the commands
  // print each as a warning (an unknown .zmx keyword, an unknown ISET JSON key).
  std::vector<std::string> warnings;
};

// The exact shape of a prescription row (radius, conic, asphere coefficients; the clear
// semi-aperture bounds an even asphere).
SurfaceShape surface_shape_of(const LensSurfaceSpec& spec);

}  // namespace lr
