#include "optics/surface.h"

#include <bit>
#include <cstring>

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
    // P(rho) = sum_k A[k] rho^(k+1), so |P''| <= sum_k (k+1) k |A[k]| rho_max^(k-1) on
    // [0, rho_max] (each term's magnitude rises with rho).
    const double rho_max = s.extent_radius_mm * s.extent_radius_mm;
    double bound = 0, power = 1;
    for (int k = 1; k < kCoefficients; ++k, power *= rho_max)
      bound += (k + 1) * k * std::abs(coefficients[size_t(k)]) * power;
    float rounded = float(bound);  // inf beyond float's range: then no point passes the test
    if (double(rounded) < bound) rounded = std::nextafter(rounded, std::numeric_limits<float>::infinity());
    s.polynomial_second_derivative_bound = rounded;
    s.polynomial_terms = (unsigned char)asphere_polynomial_terms(coefficients);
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

namespace {

// The vectorised part of intersect_even_asphere_batch, for a polynomial of `Terms`
// coefficients (fewer terms, fewer multiply-adds; the same results). It reads and writes
// doubles and 64-bit integers only (not the 32-bit ray codes), so that GCC vectorises it with
// one register per value (4 lanes in AVX2) instead of two (8 lanes, to match 32-bit lanes),
// which spilled half its values to the stack. Two loops, the start and first step in one, the
// evaluation that tests convergence in the other: each lane's work is one long chain of
// dependent operations (the polynomials by Horner's scheme, three divisions), and in shorter
// loop bodies the processor overlaps more lanes' chains (lens_bench CPU time with A4..A16:
// 259 -> 204 ns/ray, for 4% more instructions: the inputs are loaded twice).
template <int Terms>
__attribute__((always_inline)) inline void even_asphere_batch_lanes(const SurfaceShape& s, double vertex_z_mm, int n,
                                                                     const double* __restrict ox, const double* __restrict oy,
                                                                     const double* __restrict oz, const double* __restrict dx,
                                                                     const double* __restrict dy, const double* __restrict dz,
                                                                     double* __restrict t, int64_t* __restrict settled,
                                                                     AsphereBatchResult& out) {
  for (int i = 0; i < n; ++i)
    t[i] = even_asphere_first_steps<true, Terms>(s, ox[i], oy[i], oz[i] - vertex_z_mm, dx[i], dy[i], dz[i]);
  for (int i = 0; i < n; ++i) {
    const double x = ox[i], y = oy[i], z = oz[i] - vertex_z_mm, ux = dx[i], uy = dy[i], uz = dz[i];
    const double ti = t[i];
    const AsphereNewtonPoint e = evaluate_even_asphere<true, Terms>(s, x, y, z, ux, uy, uz, ti);
    const bool hit = even_asphere_accepted<true>(s, e, ti);
    settled[i] = even_asphere_settled(e);
    out.t[i] = hit ? ti - e.step : std::numeric_limits<double>::quiet_NaN();  // batch_asphere_t
    out.radial[i] = e.radial, out.axial[i] = e.axial;
  }
}

// Bit i: lane i is alive and was left without an acceptable crossing. The flags are made as
// bytes (a vectorised loop) and packed eight at a time (bytes of 0 or 1 times
// 0x0102040810204080 gather their low bits into the top byte, no carries), so that finding
// the few lanes left costs a handful of instructions instead of a test per lane.
inline uint64_t even_asphere_lanes_left(int n, const int* __restrict code, const AsphereBatchResult& out) {
  alignas(8) unsigned char left[64] = {};
  for (int i = 0; i < n; ++i) left[i] = (code[i] == 0) & (out.t[i] != out.t[i]);  // NaN: not accepted
  uint64_t mask = 0;
  for (int w = 0; w < 8; ++w) {
    uint64_t bytes;
    std::memcpy(&bytes, left + 8 * w, 8);
    // Byte k (bit 8k) lands on bit 56 + k: the top byte holds the 8 flags in lane order.
    mask |= ((bytes * 0x0102040810204080ull) >> 56) << (8 * w);
  }
  return mask;
}

// Cloned per instruction set inside this file only: clang 14 binds callers in other files of
// an exported target_clones function (declared without the attribute) to its first clone,
// AVX-512, which is an illegal instruction on machines without it.
__attribute__((target_clones("avx512f", "avx2", "default")))
void even_asphere_batch(const SurfaceShape& shape, double vertex_z_mm, int n, const double* __restrict ox,
                        const double* __restrict oy, const double* __restrict oz, const double* __restrict dx,
                        const double* __restrict dy, const double* __restrict dz, const int* __restrict code,
                        AsphereBatchResult& out) {
  const SurfaceShape s = shape;  // a local copy: the stores below cannot alias it
  alignas(64) double t[64];
  alignas(64) int64_t settled[64];
  const int terms = s.polynomial_terms;
  if (terms <= 2) even_asphere_batch_lanes<2>(s, vertex_z_mm, n, ox, oy, oz, dx, dy, dz, t, settled, out);
  else if (terms <= 4) even_asphere_batch_lanes<4>(s, vertex_z_mm, n, ox, oy, oz, dx, dy, dz, t, settled, out);
  else even_asphere_batch_lanes<8>(s, vertex_z_mm, n, ox, oy, oz, dx, dy, dz, t, settled, out);
  for (uint64_t left = even_asphere_lanes_left(n, code, out); left != 0; left &= left - 1) {
    const int i = std::countr_zero(left);
    const double x = ox[i], y = oy[i], z = oz[i] - vertex_z_mm, ux = dx[i], uy = dy[i], uz = dz[i];
    // A settled lane was not accepted: to the bracketed search at once.
    const AsphereCrossing c = settled[i] != 0
                                  ? bracketed_even_asphere_search<true>(s, x, y, z, ux, uy, uz)
                                  : finish_even_asphere<true>(s, x, y, z, ux, uy, uz, t[i],
                                                              evaluate_even_asphere<true>(s, x, y, z, ux, uy, uz, t[i]));
    out.t[i] = batch_asphere_t(c), out.radial[i] = c.radial, out.axial[i] = c.axial;
  }
}

}  // namespace

void intersect_even_asphere_batch(const SurfaceShape& shape, double vertex_z_mm, int n, const double* ox,
                                  const double* oy, const double* oz, const double* dx, const double* dy,
                                  const double* dz, const int* code, AsphereBatchResult& out) {
  even_asphere_batch(shape, vertex_z_mm, n, ox, oy, oz, dx, dy, dz, code, out);
}


}  // namespace lr
