// Checks that every lens format's rows pass (lenses/FORMAT.md "Checks"), so that a .zmx, a
// JSON and a pbrt file are held to the same rules.
#pragma once
#include <optional>
#include <vector>

#include "core/error.h"
#include "optics/prescription.h"

namespace lr {

// Where each value of a surface came from, for messages.
struct SurfaceSource {
  FileLoc radius, thickness, ior, aperture, abbe;
};

enum class StopRule {
  FlatRow,  // pbrt tables: the row with radius 0 is the stop (in air: index 0 or 1); one at most
  Flagged,  // the format marks the stop (is_stop); exactly one
};

// The height below h_max at which the caps of rows a and b (b behind a, a's thickness
// apart) first cross (the axial gap t + sag_b(h) - sag_a(h) < -1 nm), or nullopt.
std::optional<double> caps_crossing_height_mm(const LensSurfaceSpec& a, const LensSurfaceSpec& b, double h_max);

// Row checks (thickness >= 0, aperture > 0 and within the surface, index >= 1, one stop, air
// behind the last surface, every value within the ranges the tracer holds: FORMAT.md) and
// the neighbouring-caps test (no coincident caps) with its outer-10% trimming rule.
// Sets is_stop / stop_index under StopRule::FlatRow. With FlatRow a table without a stop
// row passes (the caller decides: ISET image-plane markers).
void check_lens_rows(LensPrescription& lens, const std::vector<SurfaceSource>& sources, StopRule rule);

}  // namespace lr
