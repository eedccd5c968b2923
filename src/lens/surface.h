// One lens surface's shape: the intersection, normal and sag that the scalar tracer, the
// 64-ray batch tracer (lens_system.cpp), the file checks, the exit-pupil bounds and the
// drawings share, so that none of them knows how a shape is made.
//
// Vertex frame: the lens frame of lens_system.h shifted so that the surface's vertex is the
// origin; +z toward the scene. The sag s(r) is the surface's axial displacement toward the
// film at distance r from the axis, so the surface is the set z = -s(r). With curvature
// c = 1/R (a file radius R > 0 puts the centre of curvature toward the film), conic
// constant k and coefficients A_2 .. A_16, the even asphere is (Zemax OpticStudio manual,
// "Even Asphere"; ISO 10110-12:2019 eq. (1) with A_2 added):
//   s(r) = c r^2 / (1 + sqrt(1 - (1 + k) c^2 r^2)) + A_2 r^2 + A_4 r^4 + ... + A_16 r^16.
// k = 0 is a sphere, -1 a paraboloid, < -1 a hyperboloid, (-1, 0) a prolate and > 0 an
// oblate ellipsoid. Sign conventions are Zemax's: its +z runs from the object to the image,
// i.e. toward the film, the direction in which s is measured here.
//
// The intersection functions are inline and branch-free per ray (no early exits), so that
// the batch tracer can call them on every lane and the compiler vectorises across rays;
// the scalar tracer calls the same functions, so both agree.
#pragma once
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

namespace lr {

enum class SurfaceKind : unsigned char {
  Flat,         // the plane z = 0 (stops, plates)
  Sphere,       // radius R
  Conic,        // k != 0, no polynomial: intersected in closed form
  EvenAsphere,  // any polynomial term: bracketed Newton iteration
};

struct SurfaceShape {
  static constexpr int kCoefficients = 8;  // A_2, A_4, ..., A_16

  SurfaceKind kind = SurfaceKind::Flat;
  double radius_mm = 0;         // signed file radius; 0 when flat (c = 0)
  double curvature_per_mm = 0;  // c = 1 / R; 0 when flat
  double conic = 0;             // k
  std::array<double, kCoefficients> coefficients{};  // A_{2i+2}, mm^(-2i-1)
  // Even asphere: where the surface is defined (its clear semi-aperture) and the range of
  // its sag there, which bound the Newton iteration; see intersect_even_asphere.
  double extent_radius_mm = 0;
  double sag_min_mm = 0, sag_max_mm = 0;  // widened by a margin (SurfaceShape::make)
  double sag_at_extent_mm = 0;

  // A sphere of file radius R; R = 0 is the flat surface (the pbrt files' convention).
  static SurfaceShape from_radius(double radius_mm);
  // The general surface; the kind is the simplest that represents it exactly (a conic or
  // polynomial on a flat base is an even asphere). semi_aperture_mm bounds an even asphere.
  static SurfaceShape make(double radius_mm, double conic, const std::array<double, kCoefficients>& coefficients,
                           double semi_aperture_mm);

  // 1 + k.
  double conic_factor() const { return 1.0 + conic; }
  // Largest height at which the surface exists: |R| on a sphere, 1 / (|c| sqrt(1 + k)) on
  // an ellipsoid, unbounded on flats, paraboloids and hyperboloids.
  double max_height_mm() const;
  // Curvature of the paraxial surface (s = (c/2 + A_2) r^2 + O(r^4)): c + 2 A_2.
  double paraxial_curvature_per_mm() const { return curvature_per_mm + 2.0 * coefficients[0]; }

  // s(h): displacement toward the film at height h, for |h| within the surface (beyond a
  // sphere's or an ellipsoid's extent, the value at its rim).
  double sag_toward_film_mm(double height_mm) const;
  // ds/dh at height h (the slope of the profile; 0 on the axis).
  double sag_slope(double height_mm) const;

  // Whether a crossing at vertex-relative height z lies on the part of the surface that
  // holds the vertex: a sphere's hemisphere through the vertex, (z + R) R > 0, or a conic's
  // sheet through the vertex, 1 + (1 + k) c z >= 0; this rejects steep rays that cross the
  // far side. A NaN height passes: the tracers reject NaN crossings by their ray parameter.
  bool on_vertex_side(double z_mm) const {
    switch (kind) {
      case SurfaceKind::Sphere: return !(radius_mm * (z_mm + radius_mm) <= 0);
      case SurfaceKind::Conic: return !(1.0 + conic_factor() * curvature_per_mm * z_mm < 0);
      default: return true;
    }
  }
};

// A ray's crossing of a surface: ray parameter t (the ray is origin + t direction) and
// whether the equation has a real solution. t may still be <= 0 or NaN (tangent rays), and
// the crossing may be on the far side of the surface (SurfaceShape::on_vertex_side): the
// tracers check both.
struct SurfaceCrossing {
  double t;
  bool real;
};

// Unit normal at a point of the surface (vertex frame), facing +z (the scene) on the side
// that holds the vertex.
struct SurfaceNormal {
  double x, y, z;
};

// ---- Sphere --------------------------------------------------------------------------

// Ray (x, y, z) + t (ux, uy, uz) in the vertex frame, unit direction. Relative to the vertex
// the quadratic t^2 + 2 b t + c = 0 has
//   b = o.d + R u_z,  c = |o|^2 + 2 R o_z
// with no |o - centre|^2 - R^2 cancellation, so nearly flat surfaces (R = 50000 mm) stay
// exact. NearRoot picks the cap through the vertex: toward the scene (u_z > 0) a surface
// with R > 0 (centre toward the film) is met at the far root and one with R < 0 at the near
// root; toward the film the reverse (sphere_near_root). Each root is taken in the form
// without cancellation, -b - sqrt(b^2 - c) or c / (sqrt(b^2 - c) - b), with one division.
template <bool NearRoot>
inline SurfaceCrossing intersect_sphere(double radius_mm, double x, double y, double z, double ux, double uy, double uz) {
  const double b = x * ux + y * uy + z * uz + radius_mm * uz;
  const double c = x * x + y * y + z * z + 2.0 * radius_mm * z;
  const double disc = b * b - c;
  const double root = std::sqrt(std::max(disc, 0.0));
  const bool direct = NearRoot ? (b > 0) : (b < 0);
  const double num = direct ? (NearRoot ? -b - root : root - b) : c;
  const double den = direct ? 1.0 : (NearRoot ? root - b : -b - root);
  return {num / den, disc >= 0};
}

// Which root of intersect_sphere holds the cap through the vertex, for a ray travelling
// toward the scene (+z) or toward the film.
inline bool sphere_near_root(double radius_mm, bool toward_scene) { return toward_scene ? radius_mm < 0 : radius_mm > 0; }

// (p - centre) / R.
inline SurfaceNormal sphere_normal(double inv_radius_mm, double radius_mm, double x, double y, double z) {
  return {x * inv_radius_mm, y * inv_radius_mm, (z + radius_mm) * inv_radius_mm};
}

// ---- Flat ----------------------------------------------------------------------------

// The plane z = 0.
inline SurfaceCrossing intersect_flat(double z, double uz) { return {-z / uz, true}; }

// ---- Conic ---------------------------------------------------------------------------

// The conic's implicit form Q(p) = c (x^2 + y^2) + (1 + k) c z^2 + 2 z = 0 (the sag formula
// solved for z; Q > 0 on the scene side of the sheet through the vertex, where its gradient
// (c x, c y, 1 + (1 + k) c z) points to +z). Along the ray Q = a t^2 + 2 b t + q with
//   a = c (ux^2 + uy^2 + K uz^2),  b = c (x ux + y uy + K z uz) + uz,  q = c (x^2 + y^2 + K z^2) + 2 z,
// K = 1 + k, and dQ/dt = 2 (a t + b) = +-2 sqrt(b^2 - a q) at the roots (-b +- sqrt)/a: the
// crossing toward the scene (Q rising) is the + root whatever the sign of a (a < 0 on
// hyperboloids, a = 0 for a ray parallel to a paraboloid's asymptote), toward the film the
// - root. Each in its form without cancellation; for the sphere (K = 1) this picks the same
// root as intersect_sphere. A root at infinity (a = 0) comes back as a non-finite t.
template <bool TowardScene>
inline SurfaceCrossing intersect_conic(double c, double conic_factor, double x, double y, double z, double ux, double uy,
                                       double uz) {
  const double K = conic_factor;
  const double a = c * (ux * ux + uy * uy + K * uz * uz);
  const double b = c * (x * ux + y * uy + K * z * uz) + uz;
  const double q = c * (x * x + y * y + K * z * z) + 2.0 * z;
  const double disc = b * b - a * q;
  const double root = std::sqrt(std::max(disc, 0.0));
  const bool direct = TowardScene ? (b < 0) : (b > 0);
  const double num = direct ? (TowardScene ? root - b : -b - root) : q;
  const double den = direct ? a : (TowardScene ? -b - root : root - b);
  const double t = num / den;
  return {t, bool((disc >= 0) & (std::abs(t) <= std::numeric_limits<double>::max()))};
}

// Normalised gradient of Q.
inline SurfaceNormal conic_normal(double c, double conic_factor, double x, double y, double z) {
  const double gx = c * x, gy = c * y, gz = 1.0 + conic_factor * c * z;
  const double inv = 1.0 / std::sqrt(gx * gx + gy * gy + gz * gz);
  return {gx * inv, gy * inv, gz * inv};
}

// ---- Even asphere --------------------------------------------------------------------

// s and ds/d(rho) at rho = r^2: with q = sqrt(1 - K c^2 rho), d/d(rho) [c rho / (1 + q)]
// = c / (2 q) (from ds/dr = c r / q), plus the polynomial's derivative. One division gives
// both 1/(1 + q) and 1/q. At (or, by rounding, past) an ellipsoid's rim q is held at the
// smallest normal double, so the sag stays finite there.
struct SagAndSlope {
  double sag;    // s
  double slope;  // ds / d(rho)
};
inline SagAndSlope even_asphere_sag(const SurfaceShape& s, double rho) {
  const double c = s.curvature_per_mm;
  const double q = std::sqrt(std::max(1.0 - s.conic_factor() * c * c * rho, std::numeric_limits<double>::min()));
  const double inv = 1.0 / (q * (1.0 + q));
  const auto& A = s.coefficients;
  // Horner in rho for sum A_{2i} rho^i and its derivative sum i A_{2i} rho^(i-1), written
  // out (GCC vectorises the batch loops only without an inner loop).
  const double p = A[0] + rho * (A[1] + rho * (A[2] + rho * (A[3] + rho * (A[4] + rho * (A[5] + rho * (A[6] + rho * A[7]))))));
  const double dp = A[0] + rho * (2 * A[1] + rho * (3 * A[2] + rho * (4 * A[3] + rho * (5 * A[4] + rho * (6 * A[5] + rho * (7 * A[6] + rho * 8 * A[7]))))));
  return {c * rho * q * inv + p * rho, 0.5 * c * (1.0 + q) * inv + dp};
}

// Newton iteration state for one ray: the root is bracketed in [lo, hi] (the implicit
// function g(t) = z(t) + s(r(t)^2), negative on the film side of the surface, changes sign
// there); `done` once a Newton step moved t by at most kAsphereTolerance_mm.
struct AsphereSearch {
  double t, lo, hi;
  double slope;   // ds/d(rho) at the last evaluated point, for the normal
  // 64-bit flags, as wide as the doubles: GCC vectorises the batch loops only then.
  int64_t done;       // 1 once converged
  int64_t bracketed;  // 0: the ray does not cross the surface inside its extent
};

inline constexpr double kAsphereTolerance_mm = 1e-9;
inline constexpr int kAsphereMaxIterations = 40;

// The bracket: the part of the ray inside the extent's cylinder r <= a, inside the slab
// -s_max <= z <= -s_min that holds the surface there (widened by the margin of
// SurfaceShape::make), and at t >= 0. At an end on the slab's faces the sign of g is known;
// at an end on the cylinder g = z + s(a), with s(a) known; at t = 0 the ray starts on the
// film side (sequential tracing: the previous surface lies behind this one, checked on
// loading). No crossing in the bracket: the ray meets the surface's plane outside its
// extent. The start is the crossing of the base conic when it lies inside the bracket.
template <bool TowardScene>
inline AsphereSearch start_even_asphere(const SurfaceShape& s, double x, double y, double z, double ux, double uy,
                                        double uz) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  const double sigma = TowardScene ? 1.0 : -1.0;
  const double a2 = s.extent_radius_mm * s.extent_radius_mm;
  // Cylinder: (ux^2 + uy^2) t^2 + 2 (x ux + y uy) t + (x^2 + y^2 - a^2) <= 0, roots in the
  // forms without cancellation; a ray parallel to the axis is inside for all t or none.
  const double ca = ux * ux + uy * uy, cb = x * ux + y * uy, cc = x * x + y * y - a2;
  const double cdisc = cb * cb - ca * cc;
  const double croot = std::sqrt(std::max(cdisc, 0.0));
  const bool axial = !(ca > 0);
  const double cq = cb > 0 ? -cb - croot : croot - cb;
  const double r1 = cq / ca, r2 = cc / cq;
  // (An empty interval is written as [inf, -inf]; only double selects here, so that the batch
  // loop vectorises.)
  const double r_min = r1 < r2 ? r1 : r2, r_max = r1 < r2 ? r2 : r1;
  const double c_lo = axial ? (cc <= 0 ? -inf : inf) : (cdisc < 0 ? inf : r_min);
  const double c_hi = axial ? (cc <= 0 ? inf : -inf) : (cdisc < 0 ? -inf : r_max);
  // Slab in z, entered from the film side toward the scene (sigma > 0) or the reverse.
  const double z_film = -s.sag_max_mm, z_scene = -s.sag_min_mm;
  const double t_film = (z_film - z) / uz, t_scene = (z_scene - z) / uz;
  const double s_lo = TowardScene ? t_film : t_scene, s_hi = TowardScene ? t_scene : t_film;
  const bool moving = TowardScene ? uz > 0 : uz < 0;
  const double slab_lo = moving ? s_lo : -inf, slab_hi = moving ? s_hi : inf;
  const double lo0 = c_lo > 0 ? c_lo : 0.0;
  const double lo = lo0 > slab_lo ? lo0 : slab_lo;
  const double hi = c_hi < slab_hi ? c_hi : slab_hi;
  // g at the ends (its sign only, where an end lies on the slab's faces or at t = 0).
  const bool lo_on_wall = (c_lo >= slab_lo) & (c_lo > 0);
  const bool hi_on_wall = c_hi <= slab_hi;
  const double g_lo = lo_on_wall ? sigma * (z + lo * uz + s.sag_at_extent_mm) : -1.0;
  const double g_hi = hi_on_wall ? sigma * (z + hi * uz + s.sag_at_extent_mm) : 1.0;
  const bool bracketed = moving & (lo < hi) & (g_lo <= 0) & (g_hi > 0);
  // Start: the base conic's crossing, else the middle.
  const SurfaceCrossing base = intersect_conic<TowardScene>(s.curvature_per_mm, s.conic_factor(), x, y, z, ux, uy, uz);
  const bool use_base = base.real & (base.t > lo) & (base.t < hi);
  return {.t = use_base ? base.t : 0.5 * (lo + hi), .lo = lo, .hi = hi, .slope = 0, .done = !bracketed,
          .bracketed = bracketed};
}

// One safeguarded Newton step (Numerical Recipes §9.4, rtsafe): evaluate g and g' at t,
// shrink the bracket by the sign of g, step t - g/g' if that stays inside the bracket, else
// bisect (a NaN step, from g' = 0, bisects too). A finished search is returned unchanged, so that extra steps (the batch runs
// until every lane is done) never change a lane's result.
template <bool TowardScene>
inline AsphereSearch step_even_asphere(const SurfaceShape& s, double x, double y, double z, double ux, double uy,
                                       double uz, AsphereSearch st) {
  const double sigma = TowardScene ? 1.0 : -1.0;
  const double px = x + st.t * ux, py = y + st.t * uy;
  const SagAndSlope v = even_asphere_sag(s, px * px + py * py);
  const double g = sigma * (z + st.t * uz + v.sag);
  const double dg = sigma * (uz + 2.0 * v.slope * (px * ux + py * uy));
  const double lo = g < 0 ? st.t : st.lo;
  const double hi = g < 0 ? st.hi : st.t;
  const double step = g / dg;
  const double newton = st.t - step;
  // A Newton step of at most the tolerance ends the search (the error after it is of order
  // the step squared times the curvature, far below it); it may then touch the bracket's end
  // that t itself just set.
  const bool converged = std::abs(step) <= kAsphereTolerance_mm;
  const bool inside = (newton > lo) & (newton < hi);
  const double next = (converged | inside) ? newton : 0.5 * (lo + hi);
  // Field by field (a select of whole structs goes through memory and stops vectorisation).
  const bool keep = st.done != 0;
  return {.t = keep ? st.t : next,
          .lo = keep ? st.lo : lo,
          .hi = keep ? st.hi : hi,
          .slope = keep ? st.slope : v.slope,
          .done = keep ? st.done : int64_t(converged),
          .bracketed = st.bracketed};
}

// Normal from the sag's gradient: the surface is f = z + s(x^2 + y^2) = 0, grad f =
// (2 s' x, 2 s' y, 1) with s' = ds/d(rho).
inline SurfaceNormal even_asphere_normal(double slope, double x, double y) {
  const double gx = 2.0 * slope * x, gy = 2.0 * slope * y;
  const double inv = 1.0 / std::sqrt(gx * gx + gy * gy + 1.0);
  return {gx * inv, gy * inv, inv};
}

// Status of an even-asphere search after the iterations.
enum class AsphereResult : int { Hit, OutsideExtent, NotConverged };
inline AsphereResult even_asphere_result(const AsphereSearch& st) {
  return !st.bracketed ? AsphereResult::OutsideExtent : (st.done ? AsphereResult::Hit : AsphereResult::NotConverged);
}

// The whole search for one ray (the scalar tracer).
template <bool TowardScene>
inline AsphereSearch intersect_even_asphere(const SurfaceShape& s, double x, double y, double z, double ux, double uy,
                                            double uz) {
  AsphereSearch st = start_even_asphere<TowardScene>(s, x, y, z, ux, uy, uz);
  for (int i = 0; i < kAsphereMaxIterations && !st.done; ++i) st = step_even_asphere<TowardScene>(s, x, y, z, ux, uy, uz, st);
  return st;
}

// The even-asphere crossing for a batch of rays travelling toward the scene, in structure-of-
// arrays form: start_even_asphere on every lane, then step_even_asphere on every lane until
// none is left searching (at most kAsphereMaxIterations); a lane whose `alive` is 0 is not
// searched. Each lane's result equals intersect_even_asphere's for the same ray, since a
// finished search does not change. Vertex-relative z = oz - vertex_z_mm.
struct AsphereBatchResult {
  double t[64];
  double slope[64];
  AsphereResult result[64];
};
void intersect_even_asphere_batch(const SurfaceShape& s, double vertex_z_mm, int n, const double* ox, const double* oy,
                                  const double* oz, const double* dx, const double* dy, const double* dz,
                                  const int* code, AsphereBatchResult& out);

}  // namespace lr
