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
  // Even asphere: how many of the coefficients the polynomial uses (asphere_polynomial_terms),
  // which picks the batch search's unrolled polynomial; and an upper bound on |P''(rho)| over
  // the extent (rho <= extent^2), P the polynomial part of the sag as a function of
  // rho = r^2, for the Newton search's convergence test (a float rounded up). Both sit in the
  // padding after `kind`: the shape stays 128 bytes, which GCC copies inline (the batch
  // tracer copies it per surface and batch; at 136 bytes it became a call to memcpy, in the
  // spheres' trace too).
  unsigned char polynomial_terms = 0;
  float polynomial_second_derivative_bound = 0;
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

static_assert(sizeof(SurfaceShape) <= 128, "see polynomial_second_derivative_bound");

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
// The polynomial part of the sag, P(rho) = sum A_{2i} rho^i (i = 1..8), and its first
// rho-derivative, by Horner's scheme with derivatives (Knuth, TAOCP vol. 2, §4.6.4): one
// multiply-add per derivative and coefficient, on the coefficients themselves (few
// constants for the vectorised loops to hold in registers). Unrolled: GCC vectorises the
// batch loops only without an inner loop.
struct AspherePolynomial {
  double p;    // P / rho = sum A_{2i} rho^(i-1): the polynomial sag is p rho
  double dp;   // dP / d(rho)
};
// Terms: the polynomial is taken to end at A_{2 Terms} (the ones above are 0: then the result
// is the same to the bit, for finite rho, as zeros add nothing exactly).
template <int Terms = SurfaceShape::kCoefficients>
inline AspherePolynomial asphere_polynomial(const std::array<double, SurfaceShape::kCoefficients>& A, double rho) {
  static_assert(Terms >= 1 && Terms <= SurfaceShape::kCoefficients);
  // b: P / rho so far (the sum over A[k..Terms-1]); d: its derivative (the first step, from
  // d = 0, written out: 0 rho + b is b).
  double b = A[Terms - 1], d = 0;
  if constexpr (Terms >= 2) d = b, b = b * rho + A[Terms - 2];
#pragma GCC unroll 8
  for (int k = Terms - 3; k >= 0; --k) {
    d = d * rho + b;
    b = b * rho + A[k];
  }
  // P = rho b: P' = b + rho b'.
  return {b, b + rho * d};
}
// How many of the coefficients the polynomial uses (the index of its last nonzero one + 1).
inline int asphere_polynomial_terms(const std::array<double, SurfaceShape::kCoefficients>& A) {
  int terms = SurfaceShape::kCoefficients;
  while (terms > 1 && A[terms - 1] == 0) --terms;
  return terms;
}

inline SagAndSlope even_asphere_sag(const SurfaceShape& s, double rho) {
  const double c = s.curvature_per_mm;
  const double q = std::sqrt(std::max(1.0 - s.conic_factor() * c * c * rho, std::numeric_limits<double>::min()));
  const double inv = 1.0 / (q * (1.0 + q));
  const AspherePolynomial poly = asphere_polynomial(s.coefficients, rho);
  return {c * rho * q * inv + poly.p * rho, 0.5 * c * (1.0 + q) * inv + poly.dp};
}

// The crossing of an even asphere: ray parameter t, the normal's direction (the surface's
// gradient is proportional to (radial x, radial y, axial), axial > 0 on the vertex side)
// and the outcome.
enum class AsphereResult : int64_t { Hit, OutsideExtent, NotConverged };
struct AsphereCrossing {
  double t;
  double radial, axial;
  AsphereResult result;
};

// Unit normal from the gradient (radial x, radial y, axial), facing +z.
inline SurfaceNormal even_asphere_normal(double radial, double axial, double x, double y) {
  const double gx = radial * x, gy = radial * y;
  const double inv = 1.0 / std::sqrt(gx * gx + gy * gy + axial * axial);
  return {gx * inv, gy * inv, axial * inv};
}

// -- The Newton search (every ray; the batch tracer runs it on all lanes at once).
// The surface z = -s(rho) in the implicit form of its base conic: with w = z + p(rho) rho
// (the height that the conic part of the sag must take), the surface is the sheet through
// the vertex of
//   G = c rho + K c w^2 + 2 w = 0,  where h = 1 + K c w = sqrt(1 - K c^2 rho) > 0
// (the conic's Q of intersect_conic with z replaced by w; the other sheet has h < 0). G
// needs no square root, so a Newton step on G(t) along the ray costs the polynomials and
// one division: G' = c rho' + 2 h w', rho' = 2 (x ux + y uy), w' = uz + dp rho'. Its
// gradient is 2 (x m, y m, h) with m = c + 2 h dp: the normal, with no square root either.
// The search starts at the base conic's crossing (closed form), which the polynomial part
// of the sag moves by little on usual aspheres, so that Newton converges quadratically from
// the first step.
//
// Convergence: after a Newton step delta = G / G' from t, the error left is
//   e = -G'' delta^2 / (2 G')   (Taylor to second order; Numerical Recipes §9.4)
// with G'' = c rho'' + 2 K c w'^2 + 2 h w'', rho'' = 2 (ux^2 + uy^2),
// w'' = P'' rho'^2 + dp rho''. |G''| is bounded from above, with the polynomial's second
// derivative replaced by its bound over the extent (SurfaceShape::polynomial_second_
// derivative_bound, B >= |P''|):
//   |G''| <= |c rho'' + 2 K c w'^2 + 2 h dp rho''| + 2 |h| B rho'^2,
// which spares evaluating P'' (a multiply-add per coefficient) and can only make the test
// stricter than one with G'' itself (a point that passes would pass that one too). So the
// point after the step is accepted once the bound on |e| is <=
// kAsphereTolerance_mm and the step itself is at most kAsphereSettleStep_mm (so that a
// point where G'' happens to vanish is not taken for one on the quadratic model, and the
// normal, from the gradient at t, is off by at most that times the surface's curvature):
// where the start is close, one step already leaves an error far below the tolerance, and
// the search evaluates G twice per ray instead of three times (the step test |delta| <=
// tolerance would need a third evaluation).
struct AsphereNewtonPoint {
  double step;           // delta = G / G': the next Newton step is t - delta
  double dg;             // dG/dt (its sign: the direction of the crossing)
  double error;          // (bound on |G''|) delta^2, to compare with 2 |G'| times the tolerance
  double radial, axial;  // m and h
  double rho;            // x^2 + y^2
};
template <bool WithError, int Terms = SurfaceShape::kCoefficients>
inline AsphereNewtonPoint evaluate_even_asphere(const SurfaceShape& s, double x, double y, double z, double ux,
                                                double uy, double uz, double t) {
  const double c = s.curvature_per_mm, K = s.conic_factor();
  const double px = x + t * ux, py = y + t * uy, pz = z + t * uz;
  const double rho = px * px + py * py;
  const AspherePolynomial poly = asphere_polynomial<Terms>(s.coefficients, rho);
  const double w = pz + poly.p * rho;
  const double h = 1.0 + K * c * w;
  const double drho = 2.0 * (px * ux + py * uy);
  const double dw = uz + poly.dp * drho;
  const double g = c * rho + (h + 1.0) * w, dg = c * drho + 2.0 * h * dw;
  const double step = g / dg;
  double error = 0;
  if constexpr (WithError) {
    const double ddrho = 2.0 * (ux * ux + uy * uy);
    const double ddg_without_p2 = c * ddrho + 2.0 * K * c * dw * dw + 2.0 * h * poly.dp * ddrho;
    const double ddg_bound =
        std::abs(ddg_without_p2) + 2.0 * std::abs(h) * s.polynomial_second_derivative_bound * drho * drho;
    error = ddg_bound * step * step;
  }
  return {.step = step, .dg = dg, .error = error, .radial = c + 2.0 * h * poly.dp, .axial = h, .rho = rho};
}

// Newton steps taken before convergence is first checked, and the most in all (then the
// bracketed search takes over); the tolerance on the crossing along the ray.
inline constexpr int kAsphereNewtonSteps = 1;
inline constexpr int kAsphereNewtonMaxSteps = 6;
inline constexpr double kAsphereTolerance_mm = 1e-9;
inline constexpr double kAsphereSettleStep_mm = 1e-6;

template <bool TowardScene>
inline double even_asphere_newton_start(const SurfaceShape& s, double x, double y, double z, double ux, double uy,
                                        double uz) {
  // Where the ray misses the conic, t is still finite (the conic's closest approach, or
  // the like): a start as good as any, with no division of its own.
  const SurfaceCrossing base = intersect_conic<TowardScene>(s.curvature_per_mm, s.conic_factor(), x, y, z, ux, uy, uz);
  return std::abs(base.t) <= std::numeric_limits<double>::max() ? base.t : 0.0;
}
// One more Newton step from the point leaves it within kAsphereTolerance_mm of the root.
// Both tests are bitwise on ints, not && / ||: no branch, so the batch loop vectorises.
inline bool even_asphere_converged(const AsphereNewtonPoint& e) {
  return int(std::abs(e.step) <= kAsphereSettleStep_mm) & int(e.error <= 2.0 * kAsphereTolerance_mm * std::abs(e.dg));
}
// The search stops at the point: converged, or not finite (it has diverged: the bracketed
// search takes over).
inline bool even_asphere_settled(const AsphereNewtonPoint& e) {
  // (error = |G''| delta^2 is not finite where delta is not.)
  return int(even_asphere_converged(e)) | int(!(e.error <= std::numeric_limits<double>::max()));
}
// A point t is the crossing (at t - delta) when it has converged to a root ahead of the
// ray, within the clear aperture (rho <= a^2), on the sheet through the vertex (h > 0), and
// crossed in the direction of travel (G rises toward the scene: from the film side, as in
// sequential tracing). Anything else goes to the bracketed search.
template <bool TowardScene>
inline bool even_asphere_accepted(const SurfaceShape& s, const AsphereNewtonPoint& e, double t) {
  const double a2 = s.extent_radius_mm * s.extent_radius_mm;
  return even_asphere_converged(e) & ((TowardScene ? e.dg : -e.dg) > 0) & (e.axial > 0) & (e.rho <= a2) &
         (t - e.step > 0);
}

// -- The bracketed search (Numerical Recipes §9.4, rtsafe), for the rays the Newton search
// does not settle on an acceptable crossing (grazing rays, strongly curved polynomials, rays
// outside the clear aperture): slower, never wrong. It iterates on the sag form
// g(t) = z(t) + s(r(t)^2), negative on the film side of the surface, inside a bracket
// [lo, hi] where g changes sign.
struct AsphereSearch {
  double t, lo, hi;
  double slope;    // ds/d(rho) at the last evaluated point, for the normal
  bool done;       // a Newton step moved t by at most kAsphereTolerance_mm
  bool bracketed;  // false: the ray does not cross the surface inside its extent
};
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
  const double r_min = std::min(r1, r2), r_max = std::max(r1, r2);
  const double c_lo = axial ? (cc <= 0 ? -inf : inf) : (cdisc < 0 ? inf : r_min);
  const double c_hi = axial ? (cc <= 0 ? inf : -inf) : (cdisc < 0 ? -inf : r_max);
  // Slab in z, entered from the film side toward the scene (sigma > 0) or the reverse.
  const double z_film = -s.sag_max_mm, z_scene = -s.sag_min_mm;
  const double t_film = (z_film - z) / uz, t_scene = (z_scene - z) / uz;
  const double s_lo = TowardScene ? t_film : t_scene, s_hi = TowardScene ? t_scene : t_film;
  const bool moving = TowardScene ? uz > 0 : uz < 0;
  const double slab_lo = moving ? s_lo : -inf, slab_hi = moving ? s_hi : inf;
  const double lo = std::max(std::max(c_lo, 0.0), slab_lo);
  const double hi = std::min(c_hi, slab_hi);
  // g at the ends (its sign only, where an end lies on the slab's faces or at t = 0).
  const bool lo_on_wall = c_lo >= slab_lo && c_lo > 0;
  const bool hi_on_wall = c_hi <= slab_hi;
  const double g_lo = lo_on_wall ? sigma * (z + lo * uz + s.sag_at_extent_mm) : -1.0;
  const double g_hi = hi_on_wall ? sigma * (z + hi * uz + s.sag_at_extent_mm) : 1.0;
  const bool bracketed = moving && lo < hi && g_lo <= 0 && g_hi > 0;
  // No crossing in the extent (e.g. a ray past the rim): no start to look for.
  if (!bracketed) return {.t = 0.5 * (lo + hi), .lo = lo, .hi = hi, .slope = 0, .done = true, .bracketed = false};
  // Start: the base conic's crossing, else the middle.
  const SurfaceCrossing base = intersect_conic<TowardScene>(s.curvature_per_mm, s.conic_factor(), x, y, z, ux, uy, uz);
  const bool use_base = base.real && base.t > lo && base.t < hi;
  return {.t = use_base ? base.t : 0.5 * (lo + hi), .lo = lo, .hi = hi, .slope = 0, .done = false, .bracketed = true};
}

// One safeguarded Newton step: evaluate g and g' at t, shrink the bracket by the sign of g,
// step t - g/g' if that stays inside the bracket, else bisect (a NaN step, from g' = 0,
// bisects too).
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
  const bool inside = newton > lo && newton < hi;
  return {.t = (converged || inside) ? newton : 0.5 * (lo + hi), .lo = lo, .hi = hi, .slope = v.slope,
          .done = converged, .bracketed = st.bracketed};
}

template <bool TowardScene>
inline AsphereCrossing bracketed_even_asphere_search(const SurfaceShape& s, double x, double y, double z, double ux,
                                                     double uy, double uz) {
  AsphereSearch st = start_even_asphere<TowardScene>(s, x, y, z, ux, uy, uz);
  for (int i = 0; i < kAsphereMaxIterations && !st.done; ++i) st = step_even_asphere<TowardScene>(s, x, y, z, ux, uy, uz, st);
  // The sag form's gradient is (2 s' x, 2 s' y, 1).
  return {.t = st.t, .radial = 2.0 * st.slope, .axial = 1.0,
          .result = !st.bracketed ? AsphereResult::OutsideExtent : (st.done ? AsphereResult::Hit : AsphereResult::NotConverged)};
}

// -- The whole intersection for one ray. The search from point t (evaluated: e) on: more
// Newton steps until the point settles (kAsphereNewtonMaxSteps in all), the crossing if it
// is acceptable, else the bracketed search's result.
template <bool TowardScene>
inline AsphereCrossing finish_even_asphere(const SurfaceShape& s, double x, double y, double z, double ux, double uy,
                                           double uz, double t, AsphereNewtonPoint e) {
  for (int step = kAsphereNewtonSteps; step < kAsphereNewtonMaxSteps && !even_asphere_settled(e); ++step) {
    t -= e.step;
    e = evaluate_even_asphere<true>(s, x, y, z, ux, uy, uz, t);
  }
  if (even_asphere_accepted<TowardScene>(s, e, t)) return {t - e.step, e.radial, e.axial, AsphereResult::Hit};
  return bracketed_even_asphere_search<TowardScene>(s, x, y, z, ux, uy, uz);
}
// The start and the first kAsphereNewtonSteps steps (the batch tracer runs them on all
// lanes at once), then the rest.
template <bool TowardScene, int Terms = SurfaceShape::kCoefficients>
inline double even_asphere_first_steps(const SurfaceShape& s, double x, double y, double z, double ux, double uy,
                                       double uz) {
  double t = even_asphere_newton_start<TowardScene>(s, x, y, z, ux, uy, uz);
  for (int step = 0; step < kAsphereNewtonSteps; ++step)
    t -= evaluate_even_asphere<false, Terms>(s, x, y, z, ux, uy, uz, t).step;
  return t;
}
template <bool TowardScene>
inline AsphereCrossing intersect_even_asphere(const SurfaceShape& s, double x, double y, double z, double ux, double uy,
                                              double uz) {
  const double t = even_asphere_first_steps<TowardScene>(s, x, y, z, ux, uy, uz);
  return finish_even_asphere<TowardScene>(s, x, y, z, ux, uy, uz, t, evaluate_even_asphere<true>(s, x, y, z, ux, uy, uz, t));
}

// The same for a batch of rays travelling toward the scene, in structure-of-arrays form:
// the start, the first steps and the convergence test on all lanes at once (vectorised),
// then finish_even_asphere for the lanes left without an acceptable crossing, one by one
// (on usual aspheres a few rays at the rim: so no lane waits for another's extra steps). A
// lane whose code is not 0 (a dead ray) is not searched. Each lane's result equals
// intersect_even_asphere's for the same ray (to the rounding of contracted multiply-adds).
// Vertex-relative z = oz - vertex_z_mm. The outcome is carried by t, so that the batch
// tracer reads one array per lane, of the width of its other values, instead of a separate
// code (see batch_asphere_t).
struct AsphereBatchResult {
  double t[64];  // the crossing (Hit); -infinity: OutsideExtent; NaN: NotConverged
  double radial[64], axial[64];
};
inline double batch_asphere_t(const AsphereCrossing& c) {
  switch (c.result) {
    case AsphereResult::Hit: return c.t;
    case AsphereResult::OutsideExtent: return -std::numeric_limits<double>::infinity();
    case AsphereResult::NotConverged: break;
  }
  return std::numeric_limits<double>::quiet_NaN();
}
void intersect_even_asphere_batch(const SurfaceShape& s, double vertex_z_mm, int n, const double* ox, const double* oy,
                                  const double* oz, const double* dx, const double* dy, const double* dz,
                                  const int* code, AsphereBatchResult& out);

}  // namespace lr
