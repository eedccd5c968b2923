// Whole renders with known answers: furnace tests (pinhole and through the real lens),
// agreement of light sampling, BSDF sampling and MIS, determinism across thread counts,
// non-finite sample handling.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <numbers>
#include <optional>
#include <vector>

#include "camera/camera_factory.h"
#include "core/error.h"
#include "core/rng.h"
#include "lens_files/lens_file.h"
#include "optics/lens_system.h"
#include "render/renderer.h"
#include "scene/accel.h"
#include "block_stats.h"
#include "test_scenes.h"

namespace lr {
namespace {

using test::add_material;
using test::add_quad;
using test::add_sphere;
using test::lambertian;
using test::make_pinhole;

// A white sphere resting on a white floor under a uniform environment of radiance 1:
// light bounces between them before escaping (not a convex object).
Scene furnace_scene(Material white, std::optional<Material> floor = std::nullopt) {
  Scene s;
  s.environment.constant = {1, 1, 1};
  const int m = add_material(s, std::move(white));
  const int f = floor ? add_material(s, *floor) : m;
  add_sphere(s, {0, 0, 0}, 0.5f, m);
  add_quad(s, {-1.5f, -0.5f, 1.5f}, {3, 0, 0}, {0, 0, -3}, f);  // faces +y
  return s;
}

RenderSettings small_settings(int spp, int max_depth) {
  RenderSettings rs;
  rs.width = 64;
  rs.height = 64;
  rs.spp = spp;
  rs.max_depth = max_depth;
  rs.quiet = true;
  rs.threads = 2;
  return rs;
}

// Every pixel of the furnace is exactly 1 in expectation (albedo 1 everywhere, no
// absorption: every path ends in the environment; the path limit of 64 vertices cuts off
// a negligible tail). Noise comes from where light sampling and BSDF sampling see
// different occlusion (the sphere-floor crease), so the test is statistical: 16 renders of
// 4 spp with different seeds; per 8x8 block the mean over renders is within 5 standard
// errors of 1 (t with 15 dof: P(|t| > 5) ~ 2e-4 per block, ~1% over 64 blocks; fixed seeds
// make the outcome reproducible), the whole-image mean within 0.3%, and every pixel of
// the 64-spp average within 0.3 of 1.
// Options for glass: block_bias, a systematic deviation the model is allowed (rough glass:
// its tabulated energy compensation), added to each block's tolerance; max_depth, for light
// trapped by total internal reflection in a faceted sphere (0.3% of the paths through its
// centre take more than 64 vertices); pixel_tolerance, for the noisier rough-glass paths.
struct FurnaceOptions {
  double block_bias = 0;
  int max_depth = 64;
  double pixel_tolerance = 0.3;
};

void expect_furnace(const Scene& scene, double mean_tolerance, const FurnaceOptions& options = {}) {
  const Accel accel(scene);
  const Camera camera = make_pinhole({0, 0.6, 3}, {0, -0.2, 0}, 0.5, 64, 64);
  constexpr int kSeeds = 16, kBlock = 8, kBlocks = (64 / kBlock) * (64 / kBlock);
  std::vector<double> block_sum(kBlocks), block_sum2(kBlocks);
  std::vector<double> pixel_sum(64 * 64);
  for (int seed = 0; seed < kSeeds; ++seed) {
    RenderSettings rs = small_settings(4, options.max_depth);
    rs.seed = uint64_t(seed);
    const RenderResult r = render_image(accel, camera, rs);
    EXPECT_EQ(r.stats.nonfinite_samples, 0u);
    EXPECT_EQ(r.stats.camera_samples, 64u * 64u * 4u);
    EXPECT_DOUBLE_EQ(r.stats.lens_survival(), 1.0);
    std::vector<double> block(kBlocks);
    for (int y = 0; y < 64; ++y)
      for (int x = 0; x < 64; ++x) {
        const Rgb p = r.image.at(x, y);
        ASSERT_EQ(p.x, p.y);  // white: the channels agree exactly
        block[size_t((y / kBlock) * (64 / kBlock) + x / kBlock)] += p.y / (kBlock * kBlock);
        pixel_sum[size_t(y * 64 + x)] += p.y / kSeeds;
      }
    for (int b = 0; b < kBlocks; ++b) {
      block_sum[size_t(b)] += block[size_t(b)];
      block_sum2[size_t(b)] += block[size_t(b)] * block[size_t(b)];
    }
  }
  double image_mean = 0;
  for (int b = 0; b < kBlocks; ++b) {
    const double m = block_sum[size_t(b)] / kSeeds;
    const double var = std::max(0.0, (block_sum2[size_t(b)] / kSeeds - m * m) * kSeeds / (kSeeds - 1));
    EXPECT_LE(std::abs(m - 1.0), 5 * std::sqrt(var / kSeeds) + 1e-4 + options.block_bias) << "block " << b << " mean " << m;
    image_mean += m / kBlocks;
  }
  EXPECT_NEAR(image_mean, 1.0, mean_tolerance);
  for (double p : pixel_sum) EXPECT_NEAR(p, 1.0, options.pixel_tolerance);
}

TEST(Furnace, WhiteLambertianUnderUnitEnvironmentIsOneEverywhere) {
  expect_furnace(furnace_scene(lambertian({1, 1, 1})), 3e-3);
}

// The glTF dielectric with a white base is energy conserving with albedo exactly 1 (the
// base takes what the specular lobe leaves), so it passes the furnace too; the tolerance
// allows for the 0.2% accuracy of the tabulated lobe albedo.
TEST(Furnace, WhiteGlossyDielectricIsOneEverywhere) {
  Material m;
  m.base_color = {1, 1, 1};
  m.roughness = 0.4f;
  m.metallic = 0;
  expect_furnace(furnace_scene(m), 5e-3);
}

// Clear, non-absorbing glass on a white floor: every path still ends in the environment
// with its radiance (refraction compresses radiance by 1/eta^2 entering and restores it
// leaving), so the image is 1 everywhere, reflections, refractions and total internal
// reflection included. The box: rays that entered through a face meet the side faces
// beyond the critical angle (41.8 degrees) and are totally reflected.
TEST(Furnace, SmoothGlassSphereAndBoxAreOneEverywhere) {
  expect_furnace(furnace_scene(test::glass(0.0f), lambertian({1, 1, 1})), 3e-3, {.max_depth = 256});
  Scene box;
  box.environment.constant = {1, 1, 1};
  test::add_box(box, {-0.4f, -0.5f, -0.4f}, {0.4f, 0.3f, 0.4f}, add_material(box, test::glass(0.0f)));
  add_quad(box, {-1.5f, -0.5f, 1.5f}, {3, 0, 0}, {0, 0, -3}, add_material(box, lambertian({1, 1, 1})));
  expect_furnace(box, 3e-3, {.max_depth = 256});
}

// Rough glass conserves energy to the accuracy of its tabulated compensation (2%, the
// claim of render/dielectric.h, tested there lobe by lobe).
TEST(Furnace, RoughGlassSphereIsOneWithinTwoPercent) {
  expect_furnace(furnace_scene(test::glass(0.5f), lambertian({1, 1, 1})), 1e-2,
                 {.block_bias = 0.02, .max_depth = 256, .pixel_tolerance = 0.5});
}

// A perfect mirror (metallic 1, base colour 1, roughness 0: a delta lobe with reflectance 1).
TEST(Furnace, MirrorSphereIsOneEverywhere) {
  Material mirror;
  mirror.base_color = {1, 1, 1};
  mirror.metallic = 1;
  mirror.roughness = 0;
  expect_furnace(furnace_scene(mirror, lambertian({1, 1, 1})), 3e-3);
}

// Beer-Lambert through a slab: a camera looks at normal incidence through a glass slab of
// thickness d (index 1.5, attenuationColor c at attenuationDistance D, so sigma_a =
// -ln(c)/D) at an emitter of radiance 1; the environment is black. Summing the internal
// reflections (incoherently), T = (1 - R)^2 tau / (1 - R^2 tau^2) with tau = exp(-sigma_a d)
// and R = ((n - 1)/(n + 1))^2 = 0.04.
TEST(BeerLambert, SlabTransmittanceMatchesTheClosedForm) {
  Scene s;
  Material slab = test::glass(0.0f);
  slab.attenuation_color = {0.5f, 0.8f, 0.2f};
  slab.attenuation_distance_m = 0.25f;
  const float d = 0.5f;
  test::add_box(s, {-1, -1, -1 - d}, {1, 1, -1}, add_material(s, slab));
  Material lamp;
  lamp.base_color = {0, 0, 0};
  lamp.emissive = {1, 1, 1};
  add_quad(s, {-5, -5, -3}, {10, 0, 0}, {0, 10, 0}, add_material(s, lamp));  // faces +z
  const Accel accel(s);
  const Camera camera = make_pinhole({0, 0, 0}, {0, 0, -1}, 0.01, 8, 8);
  RenderSettings rs = small_settings(512, 64);
  rs.width = rs.height = 8;
  const RenderResult r = render_image(accel, camera, rs);
  const double rf = 0.04;
  for (int c = 0; c < 3; ++c) {
    const double tau = std::pow(double(slab.attenuation_color[c]), d / slab.attenuation_distance_m);
    const double expected = (1 - rf) * (1 - rf) * tau / (1 - rf * rf * tau * tau);
    double sum = 0, sum2 = 0;
    for (int y = 0; y < 8; ++y)
      for (int x = 0; x < 8; ++x) {
        const double v = r.image.at(x, y)[c];
        sum += v;
        sum2 += v * v;
      }
    const double mean = sum / 64, se = std::sqrt(std::max(0.0, sum2 / 64 - mean * mean) / 63);
    // Per sample the path either reaches the lamp with weight tau^k (k = 1, 3, ...) or not:
    // the spread between pixels (512 samples each) gives the standard error; 5 sigma.
    EXPECT_NEAR(mean, expected, 5 * se + 1e-4) << "channel " << c;
  }
}

// Through the double Gauss, a uniform environment of radiance 1 gives the film irradiance
// E = integral over the exit pupil of cos(theta) d omega: the projected solid angle of the
// exit pupil seen from the film point. Computed here independently of the camera's
// rear-element sampling and weight: uniform directions from the film centre in a cone that
// contains the rear element, traced with LensSystem::trace_from_film.
TEST(Furnace, CentrePixelThroughLensEqualsProjectedSolidAngleOfExitPupil) {
  auto lens = std::make_shared<LensSystem>(load_lens_file("lenses/dgauss.dat"), 36.36);
  // Cone half-angle: generously beyond the rear element's rim as seen from the film centre.
  const double theta_max = std::atan(1.5 * lens->rear_aperture_radius_mm() / lens->rear_z_mm());
  const double cos_max = std::cos(theta_max);
  Pcg32 rng(2024);
  constexpr int n = 1 << 21;
  double sum = 0, sum2 = 0;
  int passed_near_edge = 0;
  for (int i = 0; i < n; ++i) {
    const double z = 1.0 - rng.next_double() * (1.0 - cos_max);  // uniform in solid angle
    const double phi = 2 * std::numbers::pi * rng.next_double();
    const double s = std::sqrt(std::max(0.0, 1 - z * z));
    LensRay out;
    if (lens->trace_from_film({{0, 0, 0}, {s * std::cos(phi), s * std::sin(phi), z}}, &out).passed()) {
      sum += z;
      sum2 += z * z;
      if (z < cos_max + 0.2 * (1 - cos_max)) ++passed_near_edge;
    }
  }
  const double cone = 2 * std::numbers::pi * (1 - cos_max);
  const double expected = cone * sum / n;
  const double expected_se = cone * std::sqrt((sum2 / n - (sum / n) * (sum / n)) / n);
  EXPECT_EQ(passed_near_edge, 0) << "the cone does not contain the whole exit pupil";
  // f/2-ish lens: projected solid angle ~ pi / (4 N^2) ~ 0.2 sr.
  EXPECT_GT(expected, 0.05);
  EXPECT_LT(expected, 0.5);

  Scene scene;
  scene.environment.constant = {1, 1, 1};
  const Accel accel(scene);
  FilmGeometry film;
  film.width_px = 3;
  film.height_px = 3;
  film.diagonal_mm = 0.3;  // pixels of 0.07 mm: the irradiance is flat over the centre pixel
  const Camera camera = make_realistic_camera(Mat4::identity(), lens, film, LensSampling::RearElement);
  RenderSettings rs;
  rs.width = 3;
  rs.height = 3;
  rs.spp = 1 << 16;
  rs.max_depth = 1;
  rs.quiet = true;
  const RenderResult r = render_image(accel, camera, rs);
  const double e = r.image.at(1, 1).y;
  // Renderer noise: rear-element sampling with ~50% survival and a smooth weight, 65536
  // samples: sigma ~0.3%. Tolerance 1% plus 4 sigma of the reference.
  EXPECT_NEAR(e, expected, 0.01 * expected + 4 * expected_se) << "reference " << expected << " +- " << expected_se;
  EXPECT_GT(r.stats.lens_survival(), 0.05);
  EXPECT_LT(r.stats.lens_survival(), 1.0);
}

// Vignetting shows in the survival statistics: the film corners lose more rays than the centre.
TEST(RenderStats, LensSurvivalFallsTowardTheFilmCorners) {
  auto lens = std::make_shared<LensSystem>(load_lens_file("lenses/dgauss.dat"), 36.36);
  Scene scene;
  scene.environment.constant = {1, 1, 1};
  const Accel accel(scene);
  FilmGeometry film;
  film.width_px = 48;
  film.height_px = 32;
  const Camera camera = make_realistic_camera(Mat4::identity(), lens, film, LensSampling::RearElement);
  RenderSettings rs;
  rs.width = 48;
  rs.height = 32;
  rs.spp = 16;
  rs.max_depth = 1;
  rs.quiet = true;
  const RenderResult r = render_image(accel, camera, rs);
  uint64_t total = 0, passed = 0;
  for (int b = 0; b < kSurvivalBins; ++b) {
    total += r.stats.samples_by_radius[size_t(b)];
    passed += r.stats.passed_by_radius[size_t(b)];
  }
  EXPECT_EQ(total, r.stats.camera_samples);
  EXPECT_EQ(passed, r.stats.camera_rays_passed);
  EXPECT_GT(r.stats.lens_survival_at(0.02), r.stats.lens_survival_at(0.97));
  EXPECT_GT(r.stats.lens_survival_at(0.02), 0.0);
}

// A small room-less scene with an area light, an environment, diffuse, glossy and metal
// surfaces: light sampling alone, BSDF sampling alone and MIS estimate the same image.
Scene transport_scene() {
  Scene s;
  s.environment.constant = {0.15f, 0.2f, 0.3f};
  const int floor = add_material(s, lambertian({0.7f, 0.7f, 0.7f}));
  Material glossy;
  glossy.base_color = {0.8f, 0.3f, 0.2f};
  glossy.roughness = 0.35f;
  const int ball = add_material(s, glossy);
  Material metal;
  metal.base_color = {0.9f, 0.8f, 0.5f};
  metal.metallic = 1;
  metal.roughness = 0.5f;
  const int gold = add_material(s, metal);
  Material light;
  light.base_color = {0, 0, 0};
  light.emissive = {6, 6, 5};
  light.double_sided = false;
  const int lamp = add_material(s, light);
  add_quad(s, {-2, 0, 2}, {4, 0, 0}, {0, 0, -4}, floor);
  add_sphere(s, {-0.5f, 0.5f, 0}, 0.5f, ball, 12, 24);
  add_sphere(s, {0.6f, 0.35f, 0.4f}, 0.35f, gold, 12, 24);
  add_quad(s, {-0.5f, 2, -0.5f}, {1, 0, 0}, {0, 0, 1}, lamp);  // faces -y, toward the floor
  return s;
}

// 64x64 renders at 4 spp, depth 4, blocks of 16x16 pixels, seeds 1000, 1001, ...
test::BlockStats render_blocks(const Accel& accel, const Camera& camera, LightTransport transport, int seeds) {
  return test::render_blocks(seeds, 1000, 16, [&](uint64_t seed) {
    RenderSettings rs = small_settings(4, 4);
    rs.seed = seed;
    rs.transport = transport;
    return render_image(accel, camera, rs).image;
  });
}

// z-test per block, |z| < 4.5: with 24 render-to-render samples the statistic is
// t-distributed (23 dof), P(|t| > 4.5) ~ 2e-4 per block, ~1% over the 48 comparisons.
TEST(LightTransport, LightSamplingBsdfSamplingAndMisAgree) {
  const Scene scene = transport_scene();
  const Accel accel(scene);
  const Camera camera = make_pinhole({0, 1.2, 3.5}, {0, 0.4, 0}, 0.55, 64, 64);
  constexpr int kSeeds = 24;
  const test::BlockStats mis = render_blocks(accel, camera, LightTransport::Mis, kSeeds);
  const test::BlockStats light = render_blocks(accel, camera, LightTransport::LightSamplingOnly, kSeeds);
  const test::BlockStats bsdf = render_blocks(accel, camera, LightTransport::BsdfSamplingOnly, kSeeds);
  for (size_t b = 0; b < mis.mean.size(); ++b) {
    auto z = [&](const test::BlockStats& a, const test::BlockStats& c) { return test::block_z(a, c, b); };
    EXPECT_LT(std::abs(z(mis, light)), 4.5) << "block " << b << ": MIS " << mis.mean[b] << " light " << light.mean[b];
    EXPECT_LT(std::abs(z(mis, bsdf)), 4.5) << "block " << b << ": MIS " << mis.mean[b] << " BSDF " << bsdf.mean[b];
    EXPECT_LT(std::abs(z(light, bsdf)), 4.5) << "block " << b << ": light " << light.mean[b] << " BSDF " << bsdf.mean[b];
    // MIS is never much noisier than the better of the two.
    EXPECT_LT(mis.stderr_[b], 1.5 * std::min(light.stderr_[b], bsdf.stderr_[b]) + 1e-6) << "block " << b;
  }
}

bool bit_identical(const ImageRgb& a, const ImageRgb& b) {
  return a.width == b.width && a.height == b.height &&
         std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(Rgb)) == 0;
}

TEST(Determinism, OneAndTwoThreadsGiveBitIdenticalImages) {
  const Scene scene = transport_scene();
  const Accel accel(scene);
  const Camera camera = make_pinhole({0, 1.2, 3.5}, {0, 0.4, 0}, 0.55, 70, 50);  // partial tiles
  for (PixelFilter filter : {PixelFilter::Box, PixelFilter::Gaussian}) {
    RenderSettings rs = small_settings(4, 5);
    rs.width = 70;
    rs.height = 50;
    rs.filter = filter;
    rs.seed = 7;
    rs.threads = 1;
    const RenderResult one = render_image(accel, camera, rs);
    rs.threads = 2;
    const RenderResult two = render_image(accel, camera, rs);
    EXPECT_TRUE(bit_identical(one.image, two.image)) << "filter " << int(filter);
    EXPECT_EQ(one.stats.scene_rays, two.stats.scene_rays);
    rs.seed = 8;
    const RenderResult other = render_image(accel, camera, rs);
    EXPECT_FALSE(bit_identical(one.image, other.image)) << "the seed must matter";
  }
}

// An emitter of infinite radiance covers the left half of the view: those samples are
// dropped and counted; the image stays finite and the right half is the environment.
TEST(NonFinite, SamplesAreDroppedCountedAndNeverWritten) {
  Scene scene;
  scene.environment.constant = {0.5f, 0.5f, 0.5f};
  Material bad;
  bad.emissive = {std::numeric_limits<float>::infinity(), 1, 1};
  const int m = add_material(scene, bad);
  // Camera at the origin looking down -Z, 64 px over tan_half_width 0.5: pixel column 31.5
  // sits at x = -0.5 / 64 on the plane z = -1.
  const float edge = -0.5f / 64.0f;
  add_quad(scene, {-10, -10, -1}, {10 + edge, 0, 0}, {0, 20, 0}, m);
  const Accel accel(scene);
  const Camera camera = make_pinhole({0, 0, 0}, {0, 0, -1}, 0.5, 64, 64);
  const RenderSettings rs = small_settings(8, 3);
  const RenderResult r = render_image(accel, camera, rs);
  EXPECT_GE(r.stats.nonfinite_samples, 31u * 64u * 8u);
  EXPECT_LE(r.stats.nonfinite_samples, 32u * 64u * 8u);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      const Rgb p = r.image.at(x, y);
      ASSERT_TRUE(is_finite(p)) << x << "," << y;
      if (x < 31) {
        EXPECT_EQ(p.y, 0.0f) << "no finite sample: black, not NaN";
      }
      if (x >= 32) {
        EXPECT_FLOAT_EQ(p.y, 0.5f);
      }
    }
}

TEST(RenderSettings, InvalidSettingsAreInputErrors) {
  Scene scene;
  const Accel accel(scene);
  const Camera camera = make_pinhole({0, 0, 0}, {0, 0, -1}, 0.5, 8, 8);
  RenderSettings rs = small_settings(1, 1);
  rs.spp = 0;
  EXPECT_THROW(render_image(accel, camera, rs), InputError);
  rs = small_settings(1, 1);
  rs.max_depth = 0;
  EXPECT_THROW(render_image(accel, camera, rs), InputError);
}

}  // namespace
}  // namespace lr
