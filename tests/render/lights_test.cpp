// Light sampling against closed forms: the solid angle of a triangle (Van Oosterom &
// Strackee 1983), selection in proportion to power, an image environment's irradiance
// integral by quadrature, KHR_lights_punctual falloffs, the lat-long convention.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/rng.h"
#include "render/lights.h"
#include "render/renderer.h"
#include "scene/accel.h"
#include "test_scenes.h"

namespace lr {
namespace {

constexpr double kPi = std::numbers::pi;

TEST(LatLong, FollowsTheEnvironmentConvention) {
  auto expect_dir = [](Vec2f uv, Vec3f d) {
    const Vec3f got = direction_from_latlong(uv);
    EXPECT_NEAR(got.x, d.x, 1e-6f);
    EXPECT_NEAR(got.y, d.y, 1e-6f);
    EXPECT_NEAR(got.z, d.z, 1e-6f);
  };
  expect_dir({0.0f, 0.5f}, {0, 0, -1});   // u = 0 at -Z
  expect_dir({0.25f, 0.5f}, {1, 0, 0});   // increasing toward +X
  expect_dir({0.5f, 0.5f}, {0, 0, 1});
  expect_dir({0.3f, 0.0f}, {0, 1, 0});    // v = 0 at +Y
  Pcg32 rng(1);
  for (int i = 0; i < 1000; ++i) {
    const Vec2f uv{rng.next_float(), 0.01f + 0.98f * rng.next_float()};
    const Vec2f back = latlong_from_direction(direction_from_latlong(uv));
    EXPECT_NEAR(back.x, uv.x, 1e-5f);
    EXPECT_NEAR(back.y, uv.y, 1e-5f);
  }
}

// Solid angle of triangle (a, b, c) seen from the origin.
double triangle_solid_angle(Vec3d a, Vec3d b, Vec3d c) {
  const double la = length(a), lb = length(b), lc = length(c);
  const double num = std::abs(dot(a, cross(b, c)));
  const double den = la * lb * lc + dot(a, b) * lc + dot(a, c) * lb + dot(b, c) * la;
  return 2.0 * std::atan2(num, den);
}

TEST(LightSet, TriangleSamplingDensityIntegratesToItsSolidAngle) {
  Scene scene;
  Material lamp;
  lamp.emissive = {2, 2, 2};
  lamp.double_sided = false;
  const int m = test::add_material(scene, lamp);
  Mesh mesh;
  mesh.positions = {{-0.3f, 1.0f, -0.2f}, {0.5f, 1.2f, 0.1f}, {0.1f, 0.9f, 0.6f}};
  mesh.indices = {0, 1, 2};  // front face toward -y (toward the shading point)
  mesh.material = m;
  test::add_mesh(scene, mesh);
  const LightSet lights(scene, {-1, -1, -1}, {1, 1, 1});
  const Vec3f p{0.05f, 0.0f, 0.1f};
  Pcg32 rng(9);
  constexpr int n = 400000;
  double sum = 0, sum2 = 0;
  for (int i = 0; i < n; ++i) {
    const LightSample s = lights.sample(p, {0, 1, 0}, rng.next_float(), {rng.next_float(), rng.next_float()});
    ASSERT_GT(s.pdf, 0.0f);
    ASSERT_FALSE(s.delta);
    EXPECT_FLOAT_EQ(s.li.x, 2.0f);
    const double v = 1.0 / s.pdf;
    sum += v;
    sum2 += v * v;
    if (i % 1000 == 0) {  // the density of a hit on the same point agrees
      const Vec3f q = p + s.wi * s.distance;
      EXPECT_NEAR(lights.pdf_emitter_hit(0, 0, p, q), s.pdf, 1e-3f * s.pdf);
      const Vec2f uv[2] = {};
      EXPECT_FLOAT_EQ(lights.emitted_at_hit(0, 0, uv, -s.wi).x, 2.0f);
      EXPECT_FLOAT_EQ(lights.emitted_at_hit(0, 0, uv, s.wi).x, 0.0f);  // one-sided: back is dark
    }
  }
  const double mean = sum / n, se = std::sqrt((sum2 / n - mean * mean) / n);
  const Vec3d o = vec_cast<double>(p);
  const double omega = triangle_solid_angle(vec_cast<double>(mesh.positions[0]) - o, vec_cast<double>(mesh.positions[1]) - o,
                                            vec_cast<double>(mesh.positions[2]) - o);
  EXPECT_NEAR(mean, omega, 4 * se + 1e-6);
}

// The path tracer chooses a vertex's light and the point on it before it knows the vertex
// (LightSet::choose) and finishes the sample at the hit (sample_chosen): one choice finished at
// any shading point must be the sample that sample() draws there from the same numbers, and
// its point the triangle's point at the barycentrics of uniform_sample_triangle.
TEST(LightSet, ChoiceMadeBeforeThePointIsTheSampleAtEveryPoint) {
  Scene scene;
  Material a, b;
  a.emissive = {1, 1, 1};
  a.double_sided = false;  // one-sided: no sample from behind
  b.emissive = {3, 3, 3};
  const int ma = test::add_material(scene, a), mb = test::add_material(scene, b);
  test::add_quad(scene, {-2, 1, 0}, {1, 0, 0}, {0, 0, 1}, ma);
  test::add_quad(scene, {1, 1, 0}, {2, 0, 0}, {0, 0, 1}, mb);
  const LightSet lights(scene, {-2, 0, 0}, {3, 1, 1});
  Pcg32 rng(12);
  for (int i = 0; i < 2000; ++i) {
    const float u_select = rng.next_float();
    const Vec2f u{rng.next_float(), rng.next_float()};
    const LightChoice c = lights.choose(u_select, u);
    ASSERT_NE(c.triangle, nullptr);
    ASSERT_GT(c.selection, 0.0f);
    const Vec2f bary = uniform_sample_triangle(u);
    const Vec3f q = c.triangle->p0 + c.triangle->e1 * bary.x + c.triangle->e2 * bary.y;
    ASSERT_EQ(c.point.x, q.x);
    ASSERT_EQ(c.point.y, q.y);
    ASSERT_EQ(c.point.z, q.z);
    for (int k = 0; k < 3; ++k) {
      const Vec3f p{-3 + 6 * rng.next_float(), -1 + 3 * rng.next_float(), -1 + 2 * rng.next_float()};
      const Vec3f n = normalize(Vec3f{rng.next_float() - 0.5f, 1.0f, rng.next_float() - 0.5f});
      const LightSample s = lights.sample(p, n, u_select, u);
      const LightSample t = lights.sample_chosen(c, p, Framef::from_normal(n), u_select, u);
      ASSERT_EQ(s.pdf, t.pdf);
      ASSERT_EQ(s.distance, t.distance);
      ASSERT_EQ(s.wi.x, t.wi.x);
      ASSERT_EQ(s.wi.y, t.wi.y);
      ASSERT_EQ(s.wi.z, t.wi.z);
      ASSERT_EQ(s.li.x, t.li.x);
      ASSERT_EQ(s.delta, t.delta);
    }
  }
}

TEST(LightSet, EmittersAreChosenInProportionToPower) {
  Scene scene;
  Material a, b;
  a.emissive = {1, 1, 1};
  b.emissive = {3, 3, 3};
  const int ma = test::add_material(scene, a), mb = test::add_material(scene, b);
  test::add_quad(scene, {-2, 1, 0}, {1, 0, 0}, {0, 0, 1}, ma);  // area 1, radiance 1
  test::add_quad(scene, {1, 1, 0}, {2, 0, 0}, {0, 0, 1}, mb);   // area 2, radiance 3
  const LightSet lights(scene, {-2, 0, 0}, {3, 1, 1});
  Pcg32 rng(4);
  constexpr int n = 100000;
  int picked_b = 0;
  for (int i = 0; i < n; ++i) {
    const LightSample s = lights.sample({0, 0, 0.5f}, {0, 1, 0}, rng.next_float(), {rng.next_float(), rng.next_float()});
    if (s.li.x == 3.0f) ++picked_b;
  }
  const double expected = 6.0 / 7.0;  // power ratio 3 * 2 : 1 * 1
  EXPECT_NEAR(double(picked_b) / n, expected, 4.5 * std::sqrt(expected * (1 - expected) / n));
}

// An image environment: E[L cos / pdf] over sample() equals the irradiance integral of the
// (bilinearly interpolated) image, computed by quadrature over the sphere.
TEST(LightSet, ImageEnvironmentIsImportanceSampledWithoutBias) {
  Scene scene;
  Texture t;
  t.width = 16;
  t.height = 8;
  t.channels = 3;
  Pcg32 rng(17);
  for (int i = 0; i < t.width * t.height; ++i) {
    const float v = rng.next_float() < 0.1f ? 20.0f : rng.next_float();  // a few bright texels
    t.texels.insert(t.texels.end(), {v, 0.5f * v, 0.25f * v});
  }
  scene.textures.push_back(t);
  scene.environment.texture = 0;
  scene.environment.scale = 2;
  const LightSet lights(scene, {-1, -1, -1}, {1, 1, 1});
  const Vec3f n = normalize(Vec3f{0.3f, 0.8f, -0.2f});

  double reference = 0;
  constexpr int kTheta = 800, kPhi = 1600;
  for (int i = 0; i < kTheta; ++i)
    for (int j = 0; j < kPhi; ++j) {
      const Vec2f uv{(j + 0.5f) / kPhi, (i + 0.5f) / kTheta};
      const Vec3f d = direction_from_latlong(uv);
      const double cos_n = std::max(0.0f, dot(n, d));
      reference += lights.eval_environment(d).x * cos_n * std::sin(kPi * uv.y) * (kPi / kTheta) * (2 * kPi / kPhi);
    }
  constexpr int samples = 400000;
  double sum = 0, sum2 = 0;
  for (int i = 0; i < samples; ++i) {
    const LightSample s = lights.sample({0, 0, 0}, n, rng.next_float(), {rng.next_float(), rng.next_float()});
    double v = 0;
    if (s.pdf > 0) {
      v = s.li.x * std::max(0.0f, dot(n, s.wi)) / s.pdf;
      if (i % 1000 == 0) {
        EXPECT_NEAR(lights.pdf_environment(n, s.wi), s.pdf, 2e-3f * s.pdf);
      }
    }
    sum += v;
    sum2 += v * v;
  }
  const double mean = sum / samples, se = std::sqrt((sum2 / samples - mean * mean) / samples);
  EXPECT_NEAR(mean, reference, 4 * se + 1e-3 * reference);
}

// A constant environment is sampled by cosine around the normal: L cos / pdf = pi L.
TEST(LightSet, ConstantEnvironmentSamplesAreCosineWeighted) {
  Scene scene;
  scene.environment.constant = {0.5f, 1, 2};
  const LightSet lights(scene, {-1, -1, -1}, {1, 1, 1});
  const Vec3f n = normalize(Vec3f{1, 1, 0});
  Pcg32 rng(2);
  for (int i = 0; i < 100; ++i) {
    const LightSample s = lights.sample({0, 0, 0}, n, rng.next_float(), {rng.next_float(), rng.next_float()});
    ASSERT_GT(s.pdf, 0);
    EXPECT_NEAR(s.li.z * dot(n, s.wi) / s.pdf, 2 * kPi, 1e-3);
    EXPECT_TRUE(std::isinf(s.distance));
  }
}

TEST(LightSet, PunctualLightsFollowKhrLightsPunctual) {
  Scene scene;
  PunctualLight point;
  point.type = PunctualLight::Type::Point;
  point.intensity = 8;
  point.position = {0, 2, 0};
  scene.lights.push_back(point);
  {
    const LightSet lights(scene, {-1, -1, -1}, {1, 1, 1});
    const LightSample s = lights.sample({0, 0, 0}, {0, 1, 0}, 0.5f, {0.5f, 0.5f});
    EXPECT_TRUE(s.delta);
    EXPECT_FLOAT_EQ(s.pdf, 1.0f);
    EXPECT_FLOAT_EQ(s.li.x, 8.0f / 4.0f);  // I / d^2
    EXPECT_FLOAT_EQ(s.distance, 2.0f);
  }
  // Spot: full intensity inside the inner cone, zero outside the outer cone.
  scene.lights[0].type = PunctualLight::Type::Spot;
  scene.lights[0].direction = {0, -1, 0};
  scene.lights[0].inner_cone_rad = 0.2f;
  scene.lights[0].outer_cone_rad = 0.4f;
  {
    const LightSet lights(scene, {-1, -1, -1}, {1, 1, 1});
    EXPECT_FLOAT_EQ(lights.sample({0, 0, 0}, {0, 1, 0}, 0.5f, {0.5f, 0.5f}).li.x, 2.0f);
    EXPECT_FLOAT_EQ(lights.sample({2, 0, 0}, {0, 1, 0}, 0.5f, {0.5f, 0.5f}).li.x, 0.0f);  // 45 degrees off
  }
  // Directional: irradiance = intensity (lux), from the opposite of its direction.
  scene.lights[0].type = PunctualLight::Type::Directional;
  scene.lights[0].direction = normalize(Vec3f{1, -1, 0});
  {
    const LightSet lights(scene, {-1, -1, -1}, {1, 1, 1});
    const LightSample s = lights.sample({0, 0, 0}, {0, 1, 0}, 0.5f, {0.5f, 0.5f});
    EXPECT_FLOAT_EQ(s.li.x, 8.0f);
    EXPECT_NEAR(s.wi.x, -std::sqrt(0.5f), 1e-6f);
    EXPECT_NEAR(s.wi.y, std::sqrt(0.5f), 1e-6f);
    EXPECT_TRUE(std::isinf(s.distance));
  }
}

// The photometric-to-radiometric convention (README, "Lights"): a KHR_lights_punctual
// intensity of I candela is a radiant intensity of I in the renderer's units (W/sr), so a
// point light at distance r gives a patch facing it the irradiance E = I / r^2 (lux as
// W/m^2), and a white-ish Lambertian patch of albedo rho shows the radiance rho E / pi.
// Spot lights follow the spec's cone: full intensity inside innerConeAngle, none outside
// outerConeAngle, (saturate(cos * scale + offset))^2 between. Rendered through a pinhole
// whose single pixel sees one point, direct light only.
double rendered_radiance_at(const Scene& scene, Vec3d from, Vec3d at) {
  const Accel accel(scene);
  const Camera camera = test::make_pinhole(from, at, 1e-4, 1, 1);
  RenderSettings rs;
  rs.width = rs.height = 1;
  rs.spp = 4;
  rs.max_depth = 2;
  rs.quiet = true;
  return render_image(accel, camera, rs).image.at(0, 0).y;
}

TEST(PunctualLights, PointLightIrradianceIsIntensityOverDistanceSquared) {
  for (const double r : {0.5, 2.0, 7.0}) {
    Scene scene;
    test::add_quad(scene, {-50, -50, 0}, {100, 0, 0}, {0, 100, 0}, test::add_material(scene, test::lambertian({0.5f, 0.5f, 0.5f})));
    PunctualLight l;
    l.type = PunctualLight::Type::Point;
    l.intensity = 8;  // candela
    l.position = {0, 0, float(r)};
    scene.lights.push_back(l);
    const double expected = 0.5 / kPi * 8 / (r * r);
    EXPECT_NEAR(rendered_radiance_at(scene, {0.3, 0, r}, {0, 0, 0}), expected, 1e-4 * expected) << "r " << r;
  }
}

TEST(PunctualLights, SpotConeEdgesFollowTheSpec) {
  Scene scene;
  test::add_quad(scene, {-50, 0, 50}, {100, 0, 0}, {0, 0, -100}, test::add_material(scene, test::lambertian({1, 1, 1})));
  PunctualLight l;
  l.type = PunctualLight::Type::Spot;
  l.intensity = 10;
  l.position = {0, 3, 0};
  l.direction = {0, -1, 0};
  l.inner_cone_rad = 0.2f;
  l.outer_cone_rad = 0.4f;
  scene.lights.push_back(l);
  for (const double theta : {0.0, 0.19, 0.25, 0.3, 0.35, 0.41, 0.6}) {
    // The floor point at angle theta off the axis: distance 3 / cos, incidence theta.
    const Vec3d p{3 * std::tan(theta), 0, 0};
    const double d2 = 9 + p.x * p.x;
    const double scale = 1 / (std::cos(0.2) - std::cos(0.4)), offset = -std::cos(0.4) * scale;
    const double t = std::clamp(std::cos(theta) * scale + offset, 0.0, 1.0);
    const double expected = 1 / kPi * 10 * t * t * std::cos(theta) / d2;
    const double got = rendered_radiance_at(scene, {p.x + 0.01, 1, 0}, p);
    EXPECT_NEAR(got, expected, 1e-3 * expected + 1e-7) << "theta " << theta;
    if (theta < 0.2) {
      EXPECT_NEAR(got, 10 / kPi * std::cos(theta) / d2, 1e-3 * got);
    }
    if (theta > 0.4) {
      EXPECT_EQ(got, 0.0);
    }
  }
}

}  // namespace
}  // namespace lr
