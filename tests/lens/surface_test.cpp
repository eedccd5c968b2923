// The surface model (surface.h) against independent results: conic crossings against the
// quadric solved in long double, even-asphere sag and normal against finite differences of
// the sag formula, the Newton search against bisection, misses, and the aplanatic
// hyperboloid's perfect focus through the whole tracer.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "core/rng.h"
#include "optics/lens_system.h"
#include "optics/surface.h"

namespace lr {
namespace {

using Coefficients = std::array<double, SurfaceShape::kCoefficients>;

// The standard sag formula, written out here in long double (ISO 10110-12, Zemax "Even
// Asphere"), as the reference for SurfaceShape's.
long double reference_sag(double c, double k, const Coefficients& a, long double r) {
  const long double r2 = r * r;
  long double s = c * r2 / (1 + std::sqrt(1 - (1 + (long double)k) * c * c * r2));
  long double p = r2;
  for (double ai : a) {
    s += ai * p;
    p *= r2;
  }
  return s;
}

// The AL1815-type asphere of ../shared/zemax/lens_thorlabs_iso_8859_1.zmx (CONI -1.1, PARM
// 2..8): a strong, real even asphere.
Coefficients thorlabs_coefficients() {
  return {0, 3.69067205091E-5, -1.285461192617E-8, -1.400167659754E-10, -2.51311664812E-13, 5.01789877647E-16,
          5.855871513042E-18, -1.127794407419E-20};
}

TEST(Surface, EvenAsphereSagMatchesTheFormulaAndItsSlopeTheFiniteDifference) {
  const double c = 8.583690987124463500E-002;
  const SurfaceShape s = SurfaceShape::make(1 / c, -1.1, thorlabs_coefficients(), 9.0);
  ASSERT_EQ(s.kind, SurfaceKind::EvenAsphere);
  for (int i = 0; i <= 90; ++i) {
    const double h = 0.1 * i;
    SCOPED_TRACE(h);
    EXPECT_NEAR(s.sag_toward_film_mm(h), double(reference_sag(c, -1.1, thorlabs_coefficients(), h)), 1e-13);
    // Central difference of the reference sag, step 1e-5 mm: error ~ s''' h^2 / 6 < 1e-9.
    const long double step = 1e-5;
    const long double fd = (reference_sag(c, -1.1, thorlabs_coefficients(), h + step) -
                            reference_sag(c, -1.1, thorlabs_coefficients(), h - step)) / (2 * step);
    EXPECT_NEAR(s.sag_slope(h), double(fd), 1e-8 * (1 + std::abs(double(fd))));
  }
}

TEST(Surface, EvenAsphereNormalIsPerpendicularToTheSurface) {
  const double c = 8.583690987124463500E-002;
  const SurfaceShape s = SurfaceShape::make(1 / c, -1.1, thorlabs_coefficients(), 9.0);
  Pcg32 rng(11);
  for (int i = 0; i < 200; ++i) {
    const double x = (rng.next_double() - 0.5) * 12, y = (rng.next_double() - 0.5) * 12;
    const double rho = x * x + y * y;
    if (rho > 81) continue;
    const SagAndSlope v = even_asphere_sag(s, rho);
    // The sag form's gradient (2 s' x, 2 s' y, 1).
    const SurfaceNormal n = even_asphere_normal(2 * v.slope, 1.0, x, y);
    // Tangents of the surface z = -s(x, y) by finite differences of the reference sag.
    const long double e = 1e-6;
    auto z = [&](long double px, long double py) { return -reference_sag(c, -1.1, thorlabs_coefficients(), std::hypot(px, py)); };
    const long double tx[3] = {2 * e, 0, z(x + e, y) - z(x - e, y)};
    const long double ty[3] = {0, 2 * e, z(x, y + e) - z(x, y - e)};
    EXPECT_NEAR(std::hypot(n.x, n.y, n.z), 1.0, 1e-15);
    EXPECT_NEAR(double((n.x * tx[0] + n.y * tx[1] + n.z * tx[2]) / (2 * e)), 0.0, 1e-7);
    EXPECT_NEAR(double((n.x * ty[0] + n.y * ty[1] + n.z * ty[2]) / (2 * e)), 0.0, 1e-7);
    EXPECT_GT(n.z, 0);
  }
}

// The conic x^2 + y^2 + K z^2 + 2 R z = 0 along the ray, solved in long double with the
// textbook formula; the root of the sheet through the vertex in the direction of travel.
std::optional<long double> reference_conic_t(double R, double k, const double o[3], const double d[3], bool toward_scene) {
  const long double K = 1 + (long double)k;
  const long double a = (long double)d[0] * d[0] + (long double)d[1] * d[1] + K * d[2] * d[2];
  const long double b = 2 * ((long double)o[0] * d[0] + (long double)o[1] * d[1] + K * o[2] * d[2] + R * d[2]);
  const long double q = (long double)o[0] * o[0] + (long double)o[1] * o[1] + K * o[2] * o[2] + 2 * R * (long double)o[2];
  const long double disc = b * b - 4 * a * q;
  if (disc < 0) return std::nullopt;
  std::optional<long double> best;
  for (const long double t : {(-b - std::sqrt(disc)) / (2 * a), (-b + std::sqrt(disc)) / (2 * a)}) {
    const long double z = o[2] + t * d[2];
    if (!(t > 0) || 1 + K * z / R < 0) continue;  // behind the ray, or the other sheet
    // The crossing's direction: the gradient (x, y, K z + R) / R points to the scene side.
    const long double x = o[0] + t * d[0], y = o[1] + t * d[1];
    const long double dq = (x * d[0] + y * d[1] + (K * z + R) * d[2]) / R;
    if ((dq > 0) == toward_scene && (!best || t < *best)) best = t;
  }
  return best;
}

TEST(Surface, ConicCrossingMatchesTheQuadricInBothDirections) {
  Pcg32 rng(5);
  int compared = 0;
  for (const double k : {-3.236, -1.0, -0.5, 0.0, 0.8}) {
    for (const double R : {-40.0, 25.0}) {
      for (int i = 0; i < 400; ++i) {
        const bool toward_scene = i % 2 == 0;
        const double o[3] = {(rng.next_double() - 0.5) * 20, (rng.next_double() - 0.5) * 20,
                             toward_scene ? -15.0 : 15.0};
        double d[3] = {(rng.next_double() - 0.5) * 0.8, (rng.next_double() - 0.5) * 0.8, toward_scene ? 1.0 : -1.0};
        const double len = std::hypot(d[0], d[1], d[2]);
        for (double& v : d) v /= len;
        const auto reference = reference_conic_t(R, k, o, d, toward_scene);
        const SurfaceCrossing x = toward_scene
                                      ? intersect_conic<true>(1 / R, 1 + k, o[0], o[1], o[2], d[0], d[1], d[2])
                                      : intersect_conic<false>(1 / R, 1 + k, o[0], o[1], o[2], d[0], d[1], d[2]);
        const SurfaceShape shape = SurfaceShape::make(R, k == 0 ? 1e-300 : k, {}, 0);
        const bool found = x.real && x.t > 0 && shape.on_vertex_side(o[2] + x.t * d[2]);
        ASSERT_EQ(found, reference.has_value()) << "k " << k << " R " << R << " ray " << i;
        if (!found) continue;
        EXPECT_NEAR(x.t, double(*reference), 1e-11 * (1 + std::abs(x.t)));
        ++compared;
      }
    }
  }
  EXPECT_GT(compared, 2500);
}

TEST(Surface, ConicOfZeroConstantIsTheSphere) {
  // K = 1 in the conic formula picks the same crossing as the sphere's.
  Pcg32 rng(9);
  for (int i = 0; i < 200; ++i) {
    const double x = (rng.next_double() - 0.5) * 10, y = (rng.next_double() - 0.5) * 10, z = -3;
    const double ux = (rng.next_double() - 0.5) * 0.4, uy = (rng.next_double() - 0.5) * 0.4;
    const double uz = std::sqrt(1 - ux * ux - uy * uy);
    for (const double R : {30.0, -30.0}) {
      const SurfaceCrossing a = intersect_conic<true>(1 / R, 1.0, x, y, z, ux, uy, uz);
      const SurfaceCrossing b = sphere_near_root(R, true) ? intersect_sphere<true>(R, x, y, z, ux, uy, uz)
                                                          : intersect_sphere<false>(R, x, y, z, ux, uy, uz);
      ASSERT_TRUE(a.real && b.real);
      EXPECT_NEAR(a.t, b.t, 1e-12);
    }
  }
}

TEST(Surface, NewtonSearchAgreesWithBisectionOverTheClearAperture) {
  // Rays through a grid over the whole clear aperture, parallel and at 20 degrees, both
  // directions: every one converges, and to the root that bisection of the sag equation
  // (long double) finds.
  const double c = 8.583690987124463500E-002;
  const SurfaceShape s = SurfaceShape::make(1 / c, -1.1, thorlabs_coefficients(), 9.0);
  int rays = 0;
  for (const double tilt_deg : {0.0, 20.0}) {
    for (int ix = -20; ix <= 20; ++ix) {
      for (int iy = -20; iy <= 20; ++iy) {
        // Up to 1 um inside the rim (a crossing exactly on the rim may go either way).
        const double hx = 8.999 * ix / 20, hy = 8.999 * iy / 20;
        if (hx * hx + hy * hy > 8.999 * 8.999) continue;
        const double t = tilt_deg * std::numbers::pi / 180;
        const double ux = std::sin(t), uz = std::cos(t);
        for (const bool toward_scene : {true, false}) {
          // Start 10 mm before the surface point at (hx, hy), on the side the ray comes from.
          const double sz = -double(reference_sag(c, -1.1, thorlabs_coefficients(), std::hypot(hx, hy)));
          const double dir = toward_scene ? 1.0 : -1.0;
          const double ox = hx - dir * 10 * ux, oy = hy, oz = sz - dir * 10 * uz;
          const AsphereCrossing st = toward_scene
                                       ? intersect_even_asphere<true>(s, ox, oy, oz, dir * ux, 0, dir * uz)
                                       : intersect_even_asphere<false>(s, ox, oy, oz, dir * ux, 0, dir * uz);
          ASSERT_EQ(st.result, AsphereResult::Hit) << hx << " " << hy;
          // The ray passes through (hx, hy, sz) at t = 10, a root; it is the only one near.
          EXPECT_NEAR(st.t, 10.0, 1e-9);
          const double px = ox + st.t * dir * ux, pz = oz + st.t * dir * uz;
          EXPECT_NEAR(double(pz + reference_sag(c, -1.1, thorlabs_coefficients(), std::hypot(px, oy))), 0.0, 1e-11);
          ++rays;
        }
      }
    }
  }
  EXPECT_GT(rays, 4000);
}

TEST(Surface, NewtonConvergenceTestBoundsTheSecondDerivative) {
  // The convergence test's bound on |G''| (error / step^2) against a central difference of G'
  // along the ray (step 1e-4 mm: error ~ G'''' 1e-8 / 6, far below the tolerance): never
  // below it inside the extent, and above it by no more than the polynomial's share, 2 |h|
  // rho'^2 times the bound on |P''|. That bound against an independent P'': the second
  // difference of the long-double reference sag less its conic part, over the extent.
  const double c = 8.583690987124463500E-002;
  const SurfaceShape s = SurfaceShape::make(1 / c, -1.1, thorlabs_coefficients(), 9.0);
  auto poly = [&](long double rho) {
    const long double r = std::sqrt(std::max(rho, 0.0L));
    return reference_sag(c, -1.1, thorlabs_coefficients(), r) - reference_sag(c, -1.1, {}, r);
  };
  double largest = 0;
  for (int i = 1; i < 900; ++i) {
    const long double rho = 81.0L * i / 900, d = 1e-2L;
    const long double p2 = (poly(rho + d) - 2 * poly(rho) + poly(rho - d)) / (d * d);
    largest = std::max(largest, std::abs(double(p2)));
  }
  EXPECT_LE(largest, s.polynomial_second_derivative_bound);
  EXPECT_GT(largest, 0.1 * s.polynomial_second_derivative_bound);  // a bound, not a wild one
  Pcg32 rng(21);
  int compared = 0;
  for (int i = 0; i < 200; ++i) {
    const double x = (rng.next_double() - 0.5) * 12, y = (rng.next_double() - 0.5) * 12, z = -5;
    const double ux = (rng.next_double() - 0.5) * 0.6, uy = (rng.next_double() - 0.5) * 0.6;
    const double uz = std::sqrt(1 - ux * ux - uy * uy);
    const double t = 2 + 6 * rng.next_double(), h = 1e-4;
    const AsphereNewtonPoint e = evaluate_even_asphere<true>(s, x, y, z, ux, uy, uz, t);
    if (e.rho > 81) continue;
    const double bound = e.error / (e.step * e.step);
    const double fd = (evaluate_even_asphere<true>(s, x, y, z, ux, uy, uz, t + h).dg -
                       evaluate_even_asphere<true>(s, x, y, z, ux, uy, uz, t - h).dg) / (2 * h);
    const double drho = 2 * ((x + t * ux) * ux + (y + t * uy) * uy);
    const double share = 2 * std::abs(e.axial) * s.polynomial_second_derivative_bound * drho * drho;
    EXPECT_GE(bound, std::abs(fd) - 1e-6 * (1 + std::abs(fd))) << i;
    EXPECT_LE(bound, std::abs(fd) + 2 * share + 1e-6 * (1 + std::abs(fd))) << i;
    ++compared;
  }
  EXPECT_GT(compared, 100);
}

TEST(Surface, RaysOutsideTheExtentOrMovingAwayAreReported) {
  const double c = 8.583690987124463500E-002;
  const SurfaceShape s = SurfaceShape::make(1 / c, -1.1, thorlabs_coefficients(), 9.0);
  // Parallel to the axis at 9.5 mm: outside the 9 mm extent.
  EXPECT_EQ(intersect_even_asphere<true>(s, 9.5, 0, -20, 0, 0, 1).result, AsphereResult::OutsideExtent);
  // Moving away from the surface.
  EXPECT_EQ(intersect_even_asphere<true>(s, 1, 0, -20, 0, 0, -1).result, AsphereResult::OutsideExtent);
  // Inside: a hit.
  EXPECT_EQ(intersect_even_asphere<true>(s, 1, 0, -20, 0, 0, 1).result, AsphereResult::Hit);
  // An oblate ellipsoid (k = 3) of radius 10 ends at r = 5: a ray at r = 6 misses it.
  const SurfaceCrossing miss = intersect_conic<true>(0.1, 4.0, 6, 0, -20, 0, 0, 1);
  EXPECT_FALSE(miss.real);
}

// Plano-convex singlet, flat front toward the scene, rear surface glass -> air.
LensSystem singlet(double n, double R, double k, const Coefficients& a, double film_mm) {
  LensPrescription p;
  p.name = "singlet";
  LensSurfaceSpec front;
  front.radius_mm = 0, front.thickness_mm = 6, front.ior = n, front.aperture_diameter_mm = 24, front.is_stop = true;
  LensSurfaceSpec rear;
  rear.radius_mm = R, rear.thickness_mm = 0, rear.ior = 1, rear.aperture_diameter_mm = 24;
  rear.conic = k, rear.asphere_coefficients = a;
  p.surfaces = {front, rear};
  p.stop_index = 0;
  return LensSystem(p, film_mm);
}

// Where a ray from the scene parallel to the axis at height h crosses the axis behind the lens.
double axis_crossing_z(const LensSystem& lens, double h) {
  LensRay out;
  const TraceOutcome o = lens.trace_from_scene({{h, 0, lens.front_z_mm() + 5}, {0, 0, -1}}, &out);
  EXPECT_TRUE(o.passed()) << h;
  return out.origin.z - out.origin.x * out.direction.z / out.direction.x;
}

TEST(Surface, AplanaticHyperboloidFocusesParallelRaysToOnePoint) {
  // Inside glass of index n, a hyperboloid of eccentricity n (k = -n^2) refracts light
  // parallel to its axis into one point, R / (1 - n) behind its vertex (Descartes; Born &
  // Wolf §4.2.3). As a closed-form conic and, with a negligible r^16 term, through the
  // Newton search; the same lens with a sphere has spherical aberration of millimetres.
  const double n = 1.5168, f = 50, R = -(n - 1) * f;
  const LensSystem conic = singlet(n, R, -n * n, {}, 40);
  const LensSystem asphere = singlet(n, R, -n * n, {0, 0, 0, 0, 0, 0, 0, 1e-40}, 40);
  const LensSystem sphere = singlet(n, R, 0, {}, 40);
  ASSERT_EQ(conic.surfaces()[1].shape.kind, SurfaceKind::Conic);
  ASSERT_EQ(asphere.surfaces()[1].shape.kind, SurfaceKind::EvenAsphere);
  const double focus = conic.rear_z_mm() - f;
  for (int i = 1; i <= 24; ++i) {
    const double h = 0.5 * i - 0.01;
    EXPECT_NEAR(axis_crossing_z(conic, h), focus, 1e-9) << h;
    EXPECT_NEAR(axis_crossing_z(asphere, h), focus, 1e-9) << h;
  }
  EXPECT_GT(std::abs(axis_crossing_z(sphere, 11.99) - focus), 1.0);
}

TEST(Surface, BatchTraceMatchesScalarTraceThroughAspheres) {
  const double n = 1.5168, R = -(n - 1) * 50;
  const double c = -1 / 25.84;
  // A polynomial strong enough to matter (a few micrometres at the rim); also A4 alone and
  // all of A2..A16 (micrometres each), so that each of the batch search's unrolled
  // polynomial lengths (2, 4, 8 terms) is compared. Among these rays the batch leaves lanes
  // both to the bracketed search and to further Newton steps (hundreds of each).
  const Coefficients a = {0, 1e-6 * c, -1e-9, 0, 0, 0, 0, 0};
  const Coefficients a4 = {0, 1e-6 * c, 0, 0, 0, 0, 0, 0};
  const Coefficients all = {1e-5, 1e-6 * c, -1e-9, 1e-12, -1e-14, 1e-17, -1e-19, 1e-22};
  for (const LensSystem& lens : {singlet(n, R, -n * n, {}, 48), singlet(n, R, -2.0, a, 48), singlet(n, R, -2.0, a4, 48),
                                 singlet(n, R, -2.0, all, 48)}) {
    Pcg32 rng(3);
    LensRayBatch batch;
    batch.count = LensRayBatch::kCapacity;
    LensRay in[LensRayBatch::kCapacity];
    int passed = 0;
    for (int round = 0; round < 20; ++round) {
      for (int i = 0; i < batch.count; ++i) {
        const Vec3d film{(rng.next_double() - 0.5) * 30, (rng.next_double() - 0.5) * 30, 0};
        const Vec3d target{(rng.next_double() - 0.5) * 28, (rng.next_double() - 0.5) * 28, lens.rear_z_mm()};
        in[i] = {film, normalize(target - film)};
        batch.set(i, in[i]);
      }
      lens.trace_from_film_batch(batch);
      for (int i = 0; i < batch.count; ++i) {
        LensRay out;
        const TraceOutcome o = lens.trace_from_film(in[i], &out);
        ASSERT_EQ(o.fate, batch.fate[i]);
        ASSERT_EQ(o.surface, batch.surface[i]);
        if (!o.passed()) continue;
        ++passed;
        const LensRay b = batch.ray(i);
        EXPECT_NEAR(b.origin.x, out.origin.x, 1e-9);
        EXPECT_NEAR(b.direction.x, out.direction.x, 1e-12);
        EXPECT_NEAR(b.direction.z, out.direction.z, 1e-12);
      }
    }
    EXPECT_GT(passed, 200);
  }
}

}  // namespace
}  // namespace lr
