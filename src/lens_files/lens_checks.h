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

// The clear apertures and lengths the tracer's double arithmetic holds (lens_checks.cpp).
constexpr double kMaxLengthMm = 1e6;
constexpr double kMinApertureMm = 1e-6;

// The most surfaces a lens file may hold (lenses/FORMAT.md "Limits"). Real lenses have
// fewer than 100 (the shipped ones at most 30). The lens commands trace their rays through
// every surface: on 2 cores `lens info` costs about 17 ms per surface (its exit-pupil
// tables) and `lens plot --what bokeh`, the slowest, about 40 ms (200 surfaces: 8 s), so 128
// keeps every lens command near 5 s, under 10 s for any input (issue 25: 10,000 surfaces ran
// for minutes). Each reader checks it as soon as it counts one surface more, before any
// work per surface.
constexpr size_t kMaxLensSurfaces = 128;
// Throws InputError at `at` when `count` passes kMaxLensSurfaces.
void check_surface_count(size_t count, const FileLoc& at);

// The height below h_max at which the caps of rows a and b (b behind a, a's thickness
// apart) first cross (the axial gap t + sag_b(h) - sag_a(h) < -1 nm), or nullopt.
std::optional<double> caps_crossing_height_mm(const LensSurfaceSpec& a, const LensSurfaceSpec& b, double h_max);

// Row checks (thickness >= 0 but on the last row, whose thickness is the image distance; aperture > 0 and within the surface, index >= 1, one stop, air
// behind the last surface, every value within the ranges the tracer holds: FORMAT.md) and
// the neighbouring-caps test (no coincident caps) with its outer-10% trimming rule.
// Sets is_stop / stop_index under StopRule::FlatRow. With FlatRow a table without a stop
// row passes (the caller decides: ISET image-plane markers).
void check_lens_rows(LensPrescription& lens, const std::vector<SurfaceSource>& sources, StopRule rule);

}  // namespace lr
