// Specular chains (render/manifold.h) against closed-form optics: the reflection point on a
// sphere mirror from a one-dimensional root solve of the law of reflection, refraction through
// a glass slab against Snell's law, the generalised geometry term of a plane mirror against
// the unfolded straight line, and on a curved mirror against finite differences of re-solved
// chains.
#include "render/manifold.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "render/materials.h"
#include "scene/accel.h"
#include "test_scenes.h"

namespace lr {
namespace {

void add_smooth_sphere(Scene& scene, Vec3d centre, double radius, int rings, int segments) {
  test::add_smooth_sphere(scene, centre, radius, -1, rings, segments);
}

// The chain's single vertex seeded where the ray from `from` toward `to` meets the scene.
ChainVertex seed_toward(const Accel& accel, Vec3d from, Vec3d to, double eta_start, double eta_end, bool reflect) {
  const Ray3f ray{vec_cast<float>(from), vec_cast<float>(normalize(to - from))};
  const std::optional<Hit> hit = accel.intersect(ray);
  EXPECT_TRUE(hit.has_value());
  return chain_vertex_at(accel.scene(), *hit, eta_start, eta_end, reflect);
}

// On a sphere the reflection point lies in the plane of the centre and the two points, at the
// angle φ from the centre's direction to a where the two angles of incidence are equal
// (law of reflection). Solved by bisection, independent of the solver.
Vec3d sphere_reflection_point(Vec3d c, double r, Vec3d a, Vec3d b) {
  const Vec3d ua = normalize(a - c);
  const Vec3d v = normalize((b - c) - ua * dot(b - c, ua));  // in the plane, normal to ua
  const double phi_b = std::atan2(dot(b - c, v), dot(b - c, ua));
  auto point = [&](double phi) { return c + (ua * std::cos(phi) + v * std::sin(phi)) * r; };
  auto imbalance = [&](double phi) {  // angle to a minus angle to b, about the normal
    const Vec3d x = point(phi), n = normalize(x - c);
    return std::acos(dot(normalize(a - x), n)) - std::acos(dot(normalize(b - x), n));
  };
  double lo = 0, hi = phi_b;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (imbalance(mid) < 0) == (imbalance(lo) < 0) ? lo = mid : hi = mid;
  }
  return point(0.5 * (lo + hi));
}

TEST(Manifold, FindsTheReflectionPointOnASphereMirror) {
  Scene scene;
  const Vec3d c{0.3, -0.2, 0.1};
  const double r = 0.5;
  add_smooth_sphere(scene, c, r, 96, 192);
  const Accel accel(scene);
  const Vec3d starts[] = {{2.5, 0.4, 1.0}, {-1.0, 2.0, 2.5}, {0.2, 0.1, 4.0}};
  const Vec3d ends[] = {{-1.5, 1.8, 0.6}, {2.0, -0.5, 1.5}, {1.8, 1.9, -0.4}};
  for (int k = 0; k < 3; ++k) {
    const Vec3d a = starts[k], b = ends[k];
    // Seeded at the point toward the bisector of the two directions, off the answer.
    const Vec3d bisector = normalize(normalize(a - c) + normalize(b - c));
    ChainVertex chain[1] = {seed_toward(accel, c + bisector * 3.0, c, 1, 1, true)};
    ASSERT_TRUE(solve_specular_chain(accel, a, b, chain)) << k;
    const Vec3d x = chain[0].position(), expected = sphere_reflection_point(c, r, a, b);
    // The mesh approximates the sphere: 96 rings of a 0.5 m sphere lie within 0.07 mm of it.
    EXPECT_LT(length(x - expected), 2e-4) << k;
    // The law of reflection, with the mesh's own interpolated normal.
    const Vec3d n = chain[0].patch.normal(chain[0].u, chain[0].v);
    const Vec3d wa = normalize(a - x), wb = normalize(b - x);
    EXPECT_NEAR(dot(wa, n), dot(wb, n), 1e-8) << k;
    EXPECT_LT(std::abs(dot(cross(wa, wb), n)), 1e-8) << k;  // coplanar with the normal
  }
}

// Two refractions through a glass slab 0.1 m thick (index 1.5): Snell at each face, and the
// ray leaves parallel to how it entered, shifted sideways.
TEST(Manifold, RefractsThroughAGlassSlabAsSnellSays) {
  Scene scene;
  test::add_box(scene, {-2, -0.05f, -2}, {2, 0.05f, 2}, -1);
  const Accel accel(scene);
  const double eta = 1.5;
  const Vec3d a{-0.6, 1.0, 0.2}, b{0.5, -0.8, -0.3};
  // Seeds: where the straight line from a to b crosses the two faces.
  ChainVertex chain[2] = {seed_toward(accel, a, b, 1, eta, false), seed_toward(accel, b, a, 1, eta, false)};
  std::swap(chain[1].eta_start, chain[1].eta_end);  // inside toward a, air toward b
  ASSERT_TRUE(solve_specular_chain(accel, a, b, chain));
  const Vec3d x1 = chain[0].position(), x2 = chain[1].position();
  EXPECT_NEAR(x1.y, 0.05, 1e-6);
  EXPECT_NEAR(x2.y, -0.05, 1e-6);
  const Vec3d n{0, 1, 0};
  const Vec3d d_in = normalize(x1 - a), d_glass = normalize(x2 - x1), d_out = normalize(b - x2);
  const double sin_in = length(cross(d_in, n)), sin_glass = length(cross(d_glass, n)),
               sin_out = length(cross(d_out, n));
  EXPECT_NEAR(sin_in, eta * sin_glass, 1e-9);
  EXPECT_NEAR(sin_out, eta * sin_glass, 1e-9);
  EXPECT_NEAR(dot(d_in, d_out), 1.0, 1e-12);
  // All in the plane of incidence.
  EXPECT_NEAR(dot(cross(d_in, d_glass), n), 0.0, 1e-9);
}

// A plane mirror: the chain unfolds into a straight line of length r1 + r2, so the solid angle
// at the start per unit area at the end is |cos θ_end| / (r1 + r2)^2.
TEST(Manifold, APlaneMirrorsGeometryTermIsTheUnfoldedStraightLines) {
  Scene scene;
  test::add_quad(scene, {-2, 0, 2}, {4, 0, 0}, {0, 0, -4}, -1);  // faces +y
  const Accel accel(scene);
  const Vec3d a{-0.4, 1.2, 0.3}, b{0.9, 0.7, -0.5};
  const Vec3d normals[] = {{0, -1, 0}, normalize(Vec3d{0.3, -1, 0.4}), normalize(Vec3d{-1, 0.2, 0.1})};
  ChainVertex chain[1] = {seed_toward(accel, a, {0, 0, 0}, 1, 1, true)};
  ASSERT_TRUE(solve_specular_chain(accel, a, b, chain));
  const Vec3d x = chain[0].position();
  const double r1 = length(x - a), r2 = length(b - x);
  const Vec3d arriving = normalize(b - x);
  for (const Vec3d& n_end : normals) {
    const double expected = std::abs(dot(arriving, n_end)) / ((r1 + r2) * (r1 + r2));
    EXPECT_NEAR(chain_solid_angle_per_area(a, b, n_end, chain), expected, 1e-9 * expected);
  }
}

// The direction at the start of re-solved chains as the end moves by ±h along two tangents,
// central differences: their cross product's length is the solid angle per area.
double finite_difference_solid_angle(const Accel& accel, Vec3d a, Vec3d b, Vec3d n_end, std::span<ChainVertex> seed) {
  const Vec3d helper = std::abs(n_end.x) < 0.9 ? Vec3d{1, 0, 0} : Vec3d{0, 1, 0};
  const Vec3d t1 = normalize(cross(n_end, helper)), t2 = cross(n_end, t1);
  const double h = 1e-5;
  auto direction = [&](Vec3d end) {
    std::vector<ChainVertex> c(seed.begin(), seed.end());
    EXPECT_TRUE(solve_specular_chain(accel, a, end, c));
    return normalize(c[0].position() - a);
  };
  const Vec3d d1 = (direction(b + t1 * h) - direction(b - t1 * h)) / (2 * h);
  const Vec3d d2 = (direction(b + t2 * h) - direction(b - t2 * h)) / (2 * h);
  return length(cross(d1, d2));
}

TEST(Manifold, ACurvedMirrorsGeometryTermMatchesFiniteDifferences) {
  Scene scene;
  const Vec3d c{0, 0, 0};
  add_smooth_sphere(scene, c, 0.4, 64, 128);
  const Accel accel(scene);
  const Vec3d a{0.3, 0.5, 3.0}, b{-1.2, 1.5, 0.4};
  const Vec3d n_end = normalize(Vec3d{0.2, -1, 0.3});
  const Vec3d bisector = normalize(normalize(a - c) + normalize(b - c));
  ChainVertex chain[1] = {seed_toward(accel, c + bisector * 3.0, c, 1, 1, true)};
  ASSERT_TRUE(solve_specular_chain(accel, a, b, chain));
  const double analytic = chain_solid_angle_per_area(a, b, n_end, chain);
  const double numeric = finite_difference_solid_angle(accel, a, b, n_end, chain);
  EXPECT_NEAR(analytic, numeric, 1e-3 * numeric);
  // A convex mirror spreads the light: less than a plane mirror's at the same path length.
  const double r = length(chain[0].position() - a) + length(b - chain[0].position());
  EXPECT_LT(analytic, 1.0 / (r * r));
}

// Two refractions through a glass sphere (a ball lens), against finite differences too.
TEST(Manifold, ABallLensGeometryTermMatchesFiniteDifferences) {
  Scene scene;
  add_smooth_sphere(scene, {0, 0, 0}, 0.3, 64, 128);
  const Accel accel(scene);
  const double eta = 1.5;
  const Vec3d a{0.05, 0.02, 2.0}, b{-0.1, 0.08, -1.5};
  ChainVertex chain[2] = {seed_toward(accel, a, b, 1, eta, false), seed_toward(accel, b, a, 1, eta, false)};
  std::swap(chain[1].eta_start, chain[1].eta_end);
  ASSERT_TRUE(solve_specular_chain(accel, a, b, chain));
  EXPECT_LT(chain_residual(a, b, chain), 1e-9);
  const Vec3d n_end = normalize(Vec3d{0.1, 0.2, 1});
  const double analytic = chain_solid_angle_per_area(a, b, n_end, chain);
  const double numeric = finite_difference_solid_angle(accel, a, b, n_end, chain);
  EXPECT_NEAR(analytic, numeric, 1e-3 * numeric);
}

// A reflection on one sphere and then on another (the highlights join's TwoReflections): the
// chain solved from seeds near the answer, and its geometry term against finite differences.
TEST(Manifold, TwoSphereMirrorsGeometryTermMatchesFiniteDifferences) {
  Scene scene;
  const Vec3d c1{0, 0, 0}, c2{1.2, 0.3, -0.4};
  add_smooth_sphere(scene, c1, 0.4, 64, 128);
  add_smooth_sphere(scene, c2, 0.3, 64, 128);
  const Accel accel(scene);
  const Vec3d a{0.2, 0.4, 3.0}, b{1.0, 2.0, 0.5};
  const Vec3d n_end = normalize(Vec3d{0.1, -1, 0.2});
  // Seeds: on the second sphere toward the bisector of the first's centre and b, on the first
  // toward the bisector of a and that seed.
  const Vec3d on_second = c2 + normalize(normalize(c1 - c2) + normalize(b - c2)) * 0.3;
  const Vec3d on_first = c1 + normalize(normalize(a - c1) + normalize(on_second - c1)) * 0.4;
  ChainVertex chain[2] = {seed_toward(accel, on_first + (on_first - c1), c1, 1, 1, true),
                          seed_toward(accel, on_second + (on_second - c2), c2, 1, 1, true)};
  ASSERT_TRUE(solve_specular_chain(accel, a, b, chain));
  EXPECT_LT(chain_residual(a, b, chain), 1e-9);
  EXPECT_NEAR(length(chain[0].position() - c1), 0.4, 1e-3);
  EXPECT_NEAR(length(chain[1].position() - c2), 0.3, 1e-3);
  const double analytic = chain_solid_angle_per_area(a, b, n_end, chain);
  const double numeric = finite_difference_solid_angle(accel, a, b, n_end, chain);
  EXPECT_NEAR(analytic, numeric, 1e-3 * numeric);
}

// Light into a glass sphere, reflected inside it once or twice, and out (the highlights
// join's InternalReflection and TwoInternalReflections): the path traced forward through an
// ideal sphere by Snell's law and the law of reflection from a chosen entry, its end point b
// a metre along the exit ray; the chain solved from seeds 4 degrees off each analytic point
// lands on them (within the 128-segment tessellation's error), and its geometry term matches
// finite differences of re-solved chains.
TEST(Manifold, ChainsReflectedInsideAGlassSphereFollowSnellAndTheLawOfReflection) {
  Scene scene;
  const Vec3d c{0, 0, 0};
  const double r = 0.3, eta = 1.5;
  add_smooth_sphere(scene, c, r, 128, 256);
  const Accel accel(scene);
  const auto refract = [](Vec3d d, Vec3d n, double ratio) {  // n faces d's origin
    const double cos_i = -dot(d, n), k = 1 - ratio * ratio * (1 - cos_i * cos_i);
    return d * ratio + n * (ratio * cos_i - std::sqrt(k));
  };
  for (int reflections = 1; reflections <= 2; ++reflections) {
    SCOPED_TRACE(reflections);
    const Vec3d a{0.1, 0.05, 2.0};
    Vec3d x = normalize(Vec3d{0.12, 0.35, 1.0}) * r;  // the entry, facing a
    std::vector<Vec3d> points{x};
    Vec3d d = refract(normalize(x - a), x / r, 1 / eta);
    for (int j = 0; j <= reflections; ++j) {
      x = x + d * (-2 * dot(x, d));
      points.push_back(x);
      if (j < reflections) d = d - (x / r) * (2 * dot(d, x / r));
    }
    const Vec3d out = refract(d, -(x / r), eta), b = x + out * 1.0;
    std::vector<ChainVertex> chain;
    for (size_t j = 0; j < points.size(); ++j) {
      // 4 degrees off: the point turned about an axis normal to it.
      const Vec3d p = normalize(points[j]);
      const Vec3d axis = normalize(cross(p, Vec3d{0.3, 1, 0.2}));
      const double t = 4 * std::numbers::pi / 180;
      const Vec3d off = p * std::cos(t) + cross(axis, p) * std::sin(t);
      const bool first = j == 0, last = j + 1 == points.size();
      chain.push_back(seed_toward(accel, off * 3.0, c, first ? 1 : eta, last ? 1 : eta, !first && !last));
    }
    ASSERT_TRUE(solve_specular_chain(accel, a, b, chain));
    EXPECT_LT(chain_residual(a, b, chain), 1e-9);
    for (size_t j = 0; j < points.size(); ++j) EXPECT_LT(length(chain[j].position() - points[j]), 2e-3 * r) << j;
    const Vec3d n_end = normalize(Vec3d{0.1, 0.3, 1});
    const double analytic = chain_solid_angle_per_area(a, b, n_end, chain);
    const double numeric = finite_difference_solid_angle(accel, a, b, n_end, chain);
    EXPECT_NEAR(analytic, numeric, 1e-3 * numeric);
  }
}

// delta_lobes against sample_bsdf: the share of lobe draws that pick each delta direction, and
// the weight times probability of those draws, for chrome, smooth glass from both sides and a
// smooth plastic (a delta coat over a diffuse base).
TEST(Manifold, DeltaLobesAreWhatTheSamplerDraws) {
  Bsdf chrome = make_bsdf({0.9f, 0.7f, 0.5f}, 1, 0, 1);
  Bsdf glass_in = make_bsdf({1, 1, 1}, 0, 0, 1), glass_out = glass_in;
  set_glass(glass_in, 1, 1.5f, false, true);
  set_glass(glass_out, 1, 1.5f, false, false);
  const Bsdf plastic = make_bsdf({0.2f, 0.5f, 0.3f}, 0, 0, 1);
  const Vec3f wo = normalize(Vec3f{0.5f, -0.2f, 0.6f});
  for (const Bsdf& b : {chrome, glass_in, glass_out, plastic}) {
    const BsdfAtWo at = prepare_bsdf(b, wo);
    for (const bool transmitted : {false, true}) {
      constexpr int kDraws = 100000;
      int picked = 0;
      double value_sum[3] = {0, 0, 0};
      for (int i = 0; i < kDraws; ++i) {
        const std::optional<BsdfSample> s = sample_bsdf(at, (i + 0.5f) / kDraws, {0.3f, 0.6f});
        if (!s || !s->delta || s->transmitted != transmitted) continue;
        ++picked;
        for (int c = 0; c < 3; ++c) value_sum[c] += double(s->weight[c]) * double(s->pdf);
      }
      const DeltaLobes d = delta_lobes(at, transmitted);
      EXPECT_NEAR(d.probability, double(picked) / kDraws, 2e-5);
      if (picked > 0) {
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(d.value[c], value_sum[c] / picked, 1e-5 * d.value[c]);
      }
    }
  }
}

}  // namespace
}  // namespace lr
