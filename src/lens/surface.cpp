#include "lens/surface.h"

namespace lr {

SurfaceShape SurfaceShape::from_radius(double radius_mm) {
  if (radius_mm == 0) return {};
  return {.kind = SurfaceKind::Sphere, .radius_mm = radius_mm, .curvature_per_mm = 1.0 / radius_mm};
}

SurfaceShape SurfaceShape::make(double radius_mm, double conic, const std::array<double, kCoefficients>& coefficients,
                                double semi_aperture_mm) {
  const bool polynomial = std::any_of(coefficients.begin(), coefficients.end(), [](double a) { return a != 0; });
  if (!polynomial && (conic == 0 || radius_mm == 0)) return from_radius(radius_mm);
  SurfaceShape s{.kind = polynomial ? SurfaceKind::EvenAsphere : SurfaceKind::Conic,
                 .radius_mm = radius_mm,
                 .curvature_per_mm = radius_mm == 0 ? 0.0 : 1.0 / radius_mm,
                 .conic = conic,
                 .coefficients = coefficients};
  if (s.kind == SurfaceKind::EvenAsphere) {
    // The sag's range over the clear aperture, from samples widened by the most the sag can
    // change between two samples (|ds/dh| <= L, so by L dh): the Newton bracket's slab
    // (start_even_asphere) then has g < 0 on its film face and g > 0 on its scene face.
    s.extent_radius_mm = std::min(semi_aperture_mm, s.max_height_mm());
    constexpr int kSamples = 4096;
    const double dh = s.extent_radius_mm / kSamples;
    double lo = 0, hi = 0, max_slope = 0;
    for (int i = 0; i <= kSamples; ++i) {
      const double h = i * dh;
      const double z = s.sag_toward_film_mm(h);
      lo = std::min(lo, z), hi = std::max(hi, z);
      max_slope = std::max(max_slope, std::abs(s.sag_slope(h)));
    }
    const double margin = 2 * max_slope * dh + 1e-9 * (1 + hi - lo);
    s.sag_min_mm = lo - margin;
    s.sag_max_mm = hi + margin;
    s.sag_at_extent_mm = s.sag_toward_film_mm(s.extent_radius_mm);
  }
  return s;
}

double SurfaceShape::max_height_mm() const {
  switch (kind) {
    case SurfaceKind::Flat: return std::numeric_limits<double>::infinity();
    case SurfaceKind::Sphere: return std::abs(radius_mm);
    default: {
      const double k = conic_factor() * curvature_per_mm * curvature_per_mm;
      return k > 0 ? 1.0 / std::sqrt(k) : std::numeric_limits<double>::infinity();
    }
  }
}

double SurfaceShape::sag_toward_film_mm(double height_mm) const {
  switch (kind) {
    case SurfaceKind::Flat: return 0;
    case SurfaceKind::Sphere: {
      // R - sign(R) sqrt(R^2 - h^2): the rim of a surface with R > 0 lies toward the film.
      // The subtraction loses |R| * 1e-16 (1e-11 mm on a 50 m plate), far below any
      // tolerance that reads it.
      const double r = radius_mm;
      return r - std::copysign(std::sqrt(std::max(0.0, r * r - height_mm * height_mm)), r);
    }
    case SurfaceKind::Conic:
    case SurfaceKind::EvenAsphere: return even_asphere_sag(*this, height_mm * height_mm).sag;
  }
  return 0;
}

double SurfaceShape::sag_slope(double height_mm) const {
  switch (kind) {
    case SurfaceKind::Flat: return 0;
    case SurfaceKind::Sphere: {
      const double r = radius_mm;
      return height_mm / std::copysign(std::sqrt(std::max(0.0, r * r - height_mm * height_mm)), r);
    }
    case SurfaceKind::Conic:
    case SurfaceKind::EvenAsphere: return 2 * height_mm * even_asphere_sag(*this, height_mm * height_mm).slope;
  }
  return 0;
}

}  // namespace lr

namespace lr {

__attribute__((target_clones("avx512f", "avx2", "default")))
void intersect_even_asphere_batch(const SurfaceShape& shape, double vertex_z_mm, int n, const double* __restrict ox,
                                  const double* __restrict oy, const double* __restrict oz, const double* __restrict dx,
                                  const double* __restrict dy, const double* __restrict dz, const int* __restrict code,
                                  AsphereBatchResult& out) {
  const SurfaceShape s = shape;  // a local copy: the stores below cannot alias it
  alignas(64) double t[64], lo[64], hi[64], slope[64];
  alignas(64) int64_t done[64], bracketed[64];
  for (int i = 0; i < n; ++i) {
    const AsphereSearch st = start_even_asphere<true>(s, ox[i], oy[i], oz[i] - vertex_z_mm, dx[i], dy[i], dz[i]);
    t[i] = st.t, lo[i] = st.lo, hi[i] = st.hi, slope[i] = st.slope;
    done[i] = st.done, bracketed[i] = st.bracketed;
  }
  for (int i = 0; i < n; ++i) done[i] |= code[i] != 0;  // dead rays are not searched
  for (int iteration = 0; iteration < kAsphereMaxIterations; ++iteration) {
    int64_t searching = 0;
    for (int i = 0; i < n; ++i) searching |= done[i] == 0;
    if (searching == 0) break;
    for (int i = 0; i < n; ++i) {
      const AsphereSearch in{.t = t[i], .lo = lo[i], .hi = hi[i], .slope = slope[i], .done = done[i] != 0,
                             .bracketed = bracketed[i] != 0};
      const AsphereSearch st = step_even_asphere<true>(s, ox[i], oy[i], oz[i] - vertex_z_mm, dx[i], dy[i], dz[i], in);
      t[i] = st.t, lo[i] = st.lo, hi[i] = st.hi, slope[i] = st.slope, done[i] = st.done;
    }
  }
  for (int i = 0; i < n; ++i) {
    out.t[i] = t[i];
    out.slope[i] = slope[i];
    out.result[i] = bracketed[i] == 0 ? AsphereResult::OutsideExtent
                                      : (done[i] != 0 ? AsphereResult::Hit : AsphereResult::NotConverged);
  }
}

}  // namespace lr
