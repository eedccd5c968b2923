#include "lens_files/lens_checks.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace lr {
namespace {

std::string format_number(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

// Ranges that keep every quantity where the tracer's double arithmetic holds (the ray
// quadratic squares |R| times the track) and that every real lens is well inside: radii
// up to 1000 km (a nearly flat surface in the pbrt format, where 0 means the stop),
// thicknesses and apertures from 1 nm to 1 km, indices up to 5 (germanium, about 4 in the
// infrared, is the densest optical material in use). Issue 14: 1e308 and 1e-301 reached
// internal checks.
constexpr double kMaxRadiusMm = 1e9;
constexpr double kMaxIndex = 5;

void check_ranges(const LensSurfaceSpec& s, const SurfaceSource& src) {
  if (std::abs(s.thickness_mm) > kMaxLengthMm)
    throw InputError(src.thickness, "thickness " + format_number(s.thickness_mm) + " mm is out of range (at most " +
                                        format_number(kMaxLengthMm) + " mm)");
  if (s.aperture_diameter_mm < kMinApertureMm || s.aperture_diameter_mm > kMaxLengthMm)
    throw InputError(src.aperture, "aperture diameter " + format_number(s.aperture_diameter_mm) + " mm is out of range (" +
                                       format_number(kMinApertureMm) + " to " + format_number(kMaxLengthMm) + " mm)");
  if (std::abs(s.radius_mm) > kMaxRadiusMm)
    throw InputError(src.radius, "radius " + format_number(s.radius_mm) + " mm is out of range (|R| at most " +
                                     format_number(kMaxRadiusMm) + " mm)");
  if (s.ior > kMaxIndex)
    throw InputError(src.ior, "refractive index " + format_number(s.ior) + " is out of range (at most " +
                                  format_number(kMaxIndex) + ")");
}

// The widest axial gap between the caps of rows a and b up to h_max (0 when they coincide).
double caps_widest_gap_mm(const LensSurfaceSpec& a, const LensSurfaceSpec& b, double h_max) {
  const SurfaceShape shape_a = surface_shape_of(a), shape_b = surface_shape_of(b);
  constexpr int steps = 256;
  double widest = 0;
  for (int j = 0; j <= steps; ++j) {
    const double h = h_max * j / steps;
    widest = std::max(widest, a.thickness_mm + shape_b.sag_toward_film_mm(h) - shape_a.sag_toward_film_mm(h));
  }
  return widest;
}

}  // namespace

void check_surface_count(size_t count, const FileLoc& at) {
  if (count > kMaxLensSurfaces)
    throw InputError(at, "more than " + std::to_string(kMaxLensSurfaces) +
                             " surfaces (real lenses have fewer than 100; lenses/FORMAT.md \"Limits\")");
}

std::optional<double> caps_crossing_height_mm(const LensSurfaceSpec& a, const LensSurfaceSpec& b, double h_max) {
  const SurfaceShape shape_a = surface_shape_of(a), shape_b = surface_shape_of(b);
  auto gap = [&](double h) { return a.thickness_mm + shape_b.sag_toward_film_mm(h) - shape_a.sag_toward_film_mm(h); };
  constexpr int steps = 256;
  constexpr double tolerance_mm = 1e-9;
  for (int j = 0; j <= steps; ++j) {
    const double h = h_max * j / steps;
    if (gap(h) >= -tolerance_mm) continue;
    // Bisect for the crossing height between the last sample with a gap and this one.
    double lo = h_max * (j - 1) / steps, hi = h;
    for (int it = 0; j > 0 && it < 60; ++it) {
      const double mid = 0.5 * (lo + hi);
      (gap(mid) >= -tolerance_mm ? lo : hi) = mid;
    }
    return j > 0 ? lo : 0.0;
  }
  return std::nullopt;
}

void check_lens_rows(LensPrescription& lens, const std::vector<SurfaceSource>& sources, StopRule rule) {
  int first_stop_line = 0;
  int flagged_stop = -1;  // StopRule::Flagged
  for (size_t k = 0; k < lens.surfaces.size(); ++k) {
    LensSurfaceSpec& s = lens.surfaces[k];
    const SurfaceSource& src = sources[k];
    // The last row's thickness is the image distance, not part of the lens (FORMAT.md):
    // negative for a diverging lens's virtual image (issue 27).
    if (s.thickness_mm < 0 && k + 1 < lens.surfaces.size())
      throw InputError(src.thickness, "negative thickness " + format_number(s.thickness_mm));
    if (s.aperture_diameter_mm <= 0)
      throw InputError(src.aperture, "aperture diameter must be positive, found " + format_number(s.aperture_diameter_mm));
    check_ranges(s, src);
    if (s.abbe_number && *s.abbe_number <= 0)
      throw InputError(src.abbe, "Abbe number must be positive, found " + format_number(*s.abbe_number));
    const bool stop_row = rule == StopRule::FlatRow ? s.radius_mm == 0 : s.is_stop;
    if (rule == StopRule::FlatRow && stop_row) {
      if (s.ior != 0 && s.ior != 1)
        throw InputError(src.ior, "the aperture stop (radius 0) must be in air, index 0 or 1, found " + format_number(s.ior));
      if (first_stop_line != 0)
        throw InputError(src.radius, "second aperture stop (radius 0); the first is on line " + std::to_string(first_stop_line));
      first_stop_line = s.source_line;
      s.is_stop = true;
      lens.stop_index = int(k);
      continue;
    }
    if (stop_row) {
      if (flagged_stop >= 0)
        throw InputError(src.radius, "second aperture stop; the first is surface " + std::to_string(flagged_stop));
      flagged_stop = int(k);
    }
    // Index 0 on a stop means air, as in pbrt tables (kept so that they convert losslessly).
    if (s.ior < 1 && !(stop_row && s.ior == 0))
      throw InputError(src.ior, "refractive index must be at least 1 on a glass surface, found " + format_number(s.ior));
    const SurfaceShape shape = surface_shape_of(s);
    const double limit = shape.max_height_mm();
    if (shape.kind == SurfaceKind::Sphere && s.aperture_diameter_mm > 2 * limit)
      throw InputError(src.aperture, "aperture diameter " + format_number(s.aperture_diameter_mm) +
                                         " is larger than the sphere allows (2|R| = " + format_number(2 * limit) + ")");
    if (shape.kind != SurfaceKind::Sphere && !(s.aperture_diameter_mm < 2 * limit))
      throw InputError(src.aperture, "aperture diameter " + format_number(s.aperture_diameter_mm) +
                                         " reaches past the rim of the conic (2 / (|c| sqrt(1 + k)) = " +
                                         format_number(2 * limit) + ")");
  }
  if (rule == StopRule::Flagged) {
    if (flagged_stop < 0) throw InputError(sources.front().radius, "no aperture stop");
    lens.stop_index = flagged_stop;
  }
  if (lens.surfaces.back().ior != 1 && !(rule == StopRule::FlatRow && lens.surfaces.back().is_stop))
    throw InputError(sources.back().ior, "the medium behind the last surface (toward the film) must be air, index 1, found " +
                                             format_number(lens.surfaces.back().ior));

  // Neighbouring caps must not cross inside the smaller clear aperture: the axial gap
  // g(h) = t + sag_next(h) - sag_this(h) must stay >= 0 up to that aperture. Published
  // tables (ISET's fisheye.87deg, reversed.telephoto.42deg) state clear apertures a little
  // larger than the mounts allow, so the caps cross in the outer rim; when the crossing
  // height h0 is in the outer 10% of the aperture, the two elements simply meet there and
  // both clear apertures are trimmed to 2 h0 (noted in the comments). Crossing further in
  // is an inconsistent table (FORMAT.md).
  for (size_t k = 0; k + 1 < lens.surfaces.size(); ++k) {
    LensSurfaceSpec& a = lens.surfaces[k];
    LensSurfaceSpec& b = lens.surfaces[k + 1];
    const double h_max = 0.5 * std::min(a.aperture_diameter_mm, b.aperture_diameter_mm);
    // Two caps that touch across the whole aperture (a row repeated with thickness 0) leave
    // no room for a ray between them.
    if (caps_widest_gap_mm(a, b, h_max) <= 1e-9)
      throw InputError(sources[k + 1].radius, "this surface coincides with the surface on line " +
                                                  std::to_string(a.source_line) +
                                                  " (no gap between them anywhere in the clear aperture)");
    const std::optional<double> crossing = caps_crossing_height_mm(a, b, h_max);
    if (crossing) {
      const double h0 = *crossing;
      if (h0 < 0.9 * h_max || a.is_stop || b.is_stop) {
        std::ostringstream msg;
        msg.precision(4);
        msg << "this surface crosses the surface on line " << a.source_line << " at height " << h0
            << " mm, inside the clear semi-aperture of " << h_max << " mm; the elements intersect";
        throw InputError(sources[k + 1].radius, msg.str());
      }
      std::ostringstream note;
      note.precision(6);
      note << " lensrender: the caps on lines " << a.source_line << " and " << b.source_line << " meet at height " << h0
           << " mm; their clear apertures are trimmed to " << 2 * h0 << " mm";
      lens.comments.push_back(note.str());
      a.aperture_diameter_mm = std::min(a.aperture_diameter_mm, 2 * h0);
      b.aperture_diameter_mm = std::min(b.aperture_diameter_mm, 2 * h0);
    }
  }
}

}  // namespace lr
