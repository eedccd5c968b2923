// Manifold joins of bdpt and light tracing (render/manifold_joins.h): a lamp seen in a chrome
// and a glass sphere through the double Gauss, a thin lens and a pinhole. Both integrators
// with the joins converge to the path tracer's image (per-block z-tests), the joins take the
// noise out of the reflections, and the image is the same on 1 and 2 threads.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <ostream>
#include <string>
#include <tuple>

#include "core/rng.h"
#include "light_scenes.h"

namespace lr {
namespace {

using namespace light_test;

// A dark room with a smooth chrome and a smooth glass sphere, lit by a lamp 1.2 m across
// above them: large enough for the path tracer to converge on its reflections and on the
// caustics they throw on the walls and floor.
Scene highlight_room() {
  Scene s;
  const int dark = add_material(s, lambertian({0.1f, 0.1f, 0.1f}));
  add_quad(s, {-2, 0, 2}, {4, 0, 0}, {0, 0, -4}, dark);     // floor, faces +y
  add_quad(s, {-2, 0, -1.5f}, {4, 0, 0}, {0, 3, 0}, dark);  // back wall, faces +z
  Material chrome;
  chrome.base_color = {0.95f, 0.93f, 0.9f};
  chrome.metallic = 1;
  chrome.roughness = 0;
  test::add_smooth_sphere(s, {0.25, 0.45, 0.6}, 0.45, add_material(s, chrome), 48, 96);
  test::add_smooth_sphere(s, {-0.6, 0.35, 1.0}, 0.35, add_material(s, test::glass(0)), 48, 96);
  Material lamp;
  lamp.base_color = {0, 0, 0};
  lamp.emissive = {4, 3.6f, 3};
  lamp.double_sided = false;
  add_quad(s, {-0.6f, 2.0f, 1.4f}, {1.2f, 0, 0}, {0, 0, 1.2f}, add_material(s, lamp));  // faces -y
  return s;
}

RenderSettings joins_settings(Integrator integrator, uint64_t seed, int spp, bool manifold) {
  RenderSettings s = settings(integrator, seed, spp);
  s.max_depth = 3;
  s.manifold_joins = manifold;
  return s;
}
RenderSettings bdpt_settings(uint64_t seed, int spp, bool manifold) {
  return joins_settings(Integrator::Bdpt, seed, spp, manifold);
}

// The joins end at each camera's own vertex: a front-plane point of the double Gauss, a point
// of the thin lens's disk, the pinhole (CameraImportance::draw_front_point).
struct CameraCase {
  const char* name;
  Camera (*make)();
  friend void PrintTo(const CameraCase& c, std::ostream* os) { *os << c.name; }
};
class ManifoldJoinsThrough : public ::testing::TestWithParam<CameraCase> {};

TEST_P(ManifoldJoinsThrough, ConvergeToThePathTracersImageAndQuietTheReflections) {
  const Scene scene = highlight_room();
  const Accel accel(scene);
  const Camera camera = GetParam().make();
  constexpr int kSeeds = 16;
  auto blocks = [&](const std::function<RenderSettings(uint64_t)>& s) {
    return test::render_blocks(kSeeds, 5100, kBlock,
                               [&](uint64_t seed) { return render_image(accel, camera, s(seed)).image; });
  };
  // 128 spp per seed: one block holds the lamp seen in the glass by way of the chrome, which
  // the highlights join finds at every light path (TwoReflections) and the path tracer only by
  // hitting the lamp. At 32 spp the path tracer's 16 seeds rarely do and put that block 13%
  // low (0.000298 +- 0.000004 against 0.000342 at 32768 spp, double Gauss), where bdpt has it.
  RenderSettings path_settings = settings(Integrator::Path, 0, 128);
  path_settings.max_depth = 3;
  const test::BlockStats path = blocks([&](uint64_t seed) {
    RenderSettings s = path_settings;
    s.seed = seed;
    return s;
  });
  const test::BlockStats with = blocks([](uint64_t seed) { return bdpt_settings(seed, 8, true); });
  const test::BlockStats without = blocks([](uint64_t seed) { return bdpt_settings(seed, 8, false); });
  // Light tracing has the same joins beside its camera paths (render/integrator.h).
  const test::BlockStats light_with =
      blocks([](uint64_t seed) { return joins_settings(Integrator::Light, seed, 16, true); });
  const test::BlockStats light_without =
      blocks([](uint64_t seed) { return joins_settings(Integrator::Light, seed, 16, false); });
  size_t brightest = 0;
  for (size_t b = 0; b < path.mean.size(); ++b) {
    for (const auto& [name, other] : {std::pair{"bdpt", &with}, {"light", &light_with}})
      EXPECT_LT(std::abs(test::block_z(*other, path, b)), 4.5)
          << "block " << b << ": path " << path.mean[b] << " +- " << path.stderr_[b] << ", " << name << " "
          << other->mean[b] << " +- " << other->stderr_[b];
    if (path.mean[b] > path.mean[brightest]) brightest = b;
  }
  // The block with the lamp's reflection in the chrome: the joins find it at every sample.
  for (const auto& [name, on, off] : {std::tuple{"bdpt", &with, &without}, {"light", &light_with, &light_without}})
    EXPECT_LT(on->stderr_[brightest], 0.5 * off->stderr_[brightest])
        << name << ", block " << brightest << ": " << on->mean[brightest] << " +- " << on->stderr_[brightest]
        << " against " << off->mean[brightest] << " +- " << off->stderr_[brightest] << " without the joins";
}

// The thin lens's and the pinhole's joins through a given camera point are connect's through
// the same point: draw_front_point draws the lens point as connect does (uniform on the disk:
// the same point for the same u), front_point_pdf gives the draw's density (1 / area inside
// the disk, 0 outside; the pinhole's formal 1), and connect_through lands where connect does
// with its weight and density.
TEST(ManifoldJoins, ThinLensAndPinholeJoinThroughTheirPointsAsConnectDoes) {
  const ThinLensCamera thin = thin_lens_camera();
  const PinholeCamera pinhole = make_pinhole(kFrom, kAt, 0.45, kSize, kSize);
  const Camera thin_camera{thin}, pinhole_camera{pinhole};
  const CameraImportance thin_importance(thin_camera), pinhole_importance(pinhole_camera);
  const double lens_area_mm2 = std::numbers::pi * std::pow(thin.aperture_radius_m * 1e3, 2);
  const Vec3f eye = vec_cast<float>(kFrom);
  Pcg32 rng(77);
  int compared = 0;
  for (int i = 0; i < 2000; ++i) {
    // Scene points around the look-at point, in front of the camera.
    const Vec3f point{float(rng.next_double() * 2 - 1), float(rng.next_double() * 1.4),
                      float(rng.next_double() * 2 - 1)};
    const Vec2d u{rng.next_double(), rng.next_double()};
    const std::optional<CameraImportance::FrontPlaneDraw> draw = thin_importance.draw_front_point(point, u);
    ASSERT_TRUE(draw);
    EXPECT_NEAR(draw->pdf_per_mm2 * lens_area_mm2, 1.0, 1e-12);
    EXPECT_LE(double(length(draw->point - eye)), thin.aperture_radius_m * (1 + 1e-5));
    EXPECT_DOUBLE_EQ(thin_importance.front_point_pdf(point, draw->point), draw->pdf_per_mm2);
    const std::optional<CameraConnection> a = thin_importance.connect(point, u, kWavelengthD_nm);
    const std::optional<CameraConnection> b =
        thin_importance.connect_through(point, draw->point, draw->pdf_per_mm2, kWavelengthD_nm);
    ASSERT_EQ(a.has_value(), b.has_value()) << i;
    const std::optional<CameraImportance::FrontPlaneDraw> at_pinhole = pinhole_importance.draw_front_point(point, u);
    ASSERT_TRUE(at_pinhole);
    EXPECT_EQ(at_pinhole->pdf_per_mm2, 1.0);
    EXPECT_LT(double(length(at_pinhole->point - eye)), 1e-6);
    const std::optional<CameraConnection> c = pinhole_importance.connect(point, u, kWavelengthD_nm);
    const std::optional<CameraConnection> d =
        pinhole_importance.connect_through(point, at_pinhole->point, 1.0, kWavelengthD_nm);
    ASSERT_EQ(c.has_value(), d.has_value()) << i;
    for (const auto& [x, y] : {std::pair{&a, &b}, std::pair{&c, &d}}) {
      if (!*x) continue;
      ++compared;
      EXPECT_NEAR((*x)->raster.x, (*y)->raster.x, 1e-4);
      EXPECT_NEAR((*x)->raster.y, (*y)->raster.y, 1e-4);
      EXPECT_NEAR((*y)->weight / (*x)->weight, 1.0, 1e-5);
      EXPECT_NEAR((*y)->pdf_direction / (*x)->pdf_direction, 1.0, 1e-5);
      EXPECT_LT(double(length((*x)->camera_point - (*y)->camera_point)), 1e-6);
    }
  }
  EXPECT_GT(compared, 1000);
  // A point off the lens disk is never drawn.
  const Vec3f off_disk = vec_cast<float>(thin.world_from_camera.apply_point({thin.aperture_radius_m * 1.01, 0, 0}));
  EXPECT_EQ(thin_importance.front_point_pdf({0, 0.7f, 0}, off_disk), 0.0);
}

// A lamp facing up under a mirror ceiling: the floor is lit only through the mirror, a caustic
// that the camera path hitting the lamp after the mirror and the light path reflected onto
// the floor both make (the caustic join runs only on what the camera sees through a mirror:
// the next test), and the camera sees the lamp directly and in the mirror (the highlights
// join). A path counted twice would add up to the whole floor again.
// The lamp is single-sided: it shades the floor under it from the mirror's light for every
// integrator alike (Accel's Visibility), also for bdpt without the joins and for light
// tracing, which were 30% darker than path there while its back let camera paths through.
TEST(ManifoldJoins, ACausticFromAMirrorCeilingConvergesToThePathTracersImage) {
  Scene s;
  add_quad(s, {-2, 0, 2}, {4, 0, 0}, {0, 0, -4}, add_material(s, lambertian({0.5f, 0.5f, 0.5f})));  // floor, faces +y
  Material mirror;
  mirror.base_color = {1, 1, 1};
  mirror.metallic = 1;
  mirror.roughness = 0;
  add_quad(s, {-2, 2.2f, -2}, {4, 0, 0}, {0, 0, 4}, add_material(s, mirror));  // ceiling, faces -y
  Material lamp;
  lamp.base_color = {0, 0, 0};
  lamp.emissive = {3, 3, 3};
  lamp.double_sided = false;
  add_quad(s, {-0.3f, 0.6f, 0.3f}, {0.6f, 0, 0}, {0, 0, -0.6f}, add_material(s, lamp));  // faces +y
  const Accel accel(s);
  const Camera camera = realistic_camera();
  constexpr int kSeeds = 16;
  RenderSettings path_settings = settings(Integrator::Path, 0, 32);
  path_settings.max_depth = 3;
  const test::BlockStats path = test::render_blocks(kSeeds, 5300, kBlock, [&](uint64_t seed) {
    RenderSettings r = path_settings;
    r.seed = seed;
    return render_image(accel, camera, r).image;
  });
  const test::BlockStats with = test::render_blocks(kSeeds, 5300, kBlock, [&](uint64_t seed) {
    return render_image(accel, camera, bdpt_settings(seed, 8, true)).image;
  });
  const test::BlockStats without = test::render_blocks(kSeeds, 5300, kBlock, [&](uint64_t seed) {
    return render_image(accel, camera, bdpt_settings(seed, 8, false)).image;
  });
  const test::BlockStats light = test::render_blocks(kSeeds, 5300, kBlock, [&](uint64_t seed) {
    RenderSettings r = settings(Integrator::Light, seed, 16);
    r.max_depth = 3;
    return render_image(accel, camera, r).image;
  });
  double mean_path = 0, mean_with = 0;
  for (size_t b = 0; b < path.mean.size(); ++b) {
    for (const auto& [name, other] :
         {std::pair{"bdpt", &with}, {"bdpt without the joins", &without}, {"light", &light}})
      EXPECT_LT(std::abs(test::block_z(*other, path, b)), 4.5)
          << "block " << b << ": path " << path.mean[b] << " +- " << path.stderr_[b] << ", " << name << " "
          << other->mean[b] << " +- " << other->stderr_[b];
    mean_path += path.mean[b];
    mean_with += with.mean[b];
  }
  EXPECT_GT(mean_path, 0.0);
  EXPECT_NEAR(mean_with / mean_path, 1.0, 0.03);
}

// The caustic join solves one chain per vertex, of an object it draws in proportion to its
// solid angle (join_caustics). With a second mirror (a back wall reflecting the lamp onto the
// floor as the ceiling does) neither is drawn with probability 1, and the floor, lit only
// through the mirrors, matches the path tracer only if each drawn chain's estimate and its
// weights carry the probability it was drawn with.
TEST_P(ManifoldJoinsThrough, OneOfTwoMirrorsDrawnPerVertexConvergesToThePathTracersImage) {
  Scene s;
  add_quad(s, {-2, 0, 2}, {4, 0, 0}, {0, 0, -4}, add_material(s, lambertian({0.5f, 0.5f, 0.5f})));  // floor, faces +y
  Material mirror;
  mirror.base_color = {1, 1, 1};
  mirror.metallic = 1;
  mirror.roughness = 0;
  const int chrome = add_material(s, mirror);
  add_quad(s, {-2, 2.2f, -2}, {4, 0, 0}, {0, 0, 4}, chrome);     // ceiling, faces -y
  add_quad(s, {-2, 0, -1.2f}, {4, 0, 0}, {0, 2.2f, 0}, chrome);  // back wall, faces +z
  Material lamp;
  lamp.base_color = {0, 0, 0};
  lamp.emissive = {3, 3, 3};
  lamp.double_sided = false;
  add_quad(s, {-0.3f, 0.6f, 0.3f}, {0.6f, 0, 0}, {0, 0, -0.6f}, add_material(s, lamp));  // faces +y
  const Accel accel(s);
  const Camera camera = GetParam().make();
  constexpr int kSeeds = 16;
  // Depth 4: camera -> back mirror -> floor -> a mirror -> lamp, the caustic seen in the mirror
  // (the joins run only at vertices seen through delta vertices).
  RenderSettings path_settings = settings(Integrator::Path, 0, 256);
  path_settings.max_depth = 4;
  const test::BlockStats path = test::render_blocks(kSeeds, 5500, kBlock, [&](uint64_t seed) {
    RenderSettings r = path_settings;
    r.seed = seed;
    return render_image(accel, camera, r).image;
  });
  const auto with_joins = [&](Integrator integrator, int spp) {
    return test::render_blocks(kSeeds, 5500, kBlock, [&](uint64_t seed) {
      RenderSettings r = joins_settings(integrator, seed, spp, true);
      r.max_depth = 4;
      return render_image(accel, camera, r).image;
    });
  };
  // Light tracing's camera share runs the same caustic joins (render/integrator.h).
  const test::BlockStats with = with_joins(Integrator::Bdpt, 16), light = with_joins(Integrator::Light, 32);
  double mean_path = 0, mean_with = 0, mean_light = 0;
  for (size_t b = 0; b < path.mean.size(); ++b) {
    for (const auto& [name, other] : {std::pair{"bdpt", &with}, {"light", &light}})
      EXPECT_LT(std::abs(test::block_z(*other, path, b)), 4.5)
          << "block " << b << ": path " << path.mean[b] << " +- " << path.stderr_[b] << ", " << name << " "
          << other->mean[b] << " +- " << other->stderr_[b];
    mean_path += path.mean[b];
    mean_with += with.mean[b];
    mean_light += light.mean[b];
  }
  EXPECT_GT(mean_path, 0.0);
  EXPECT_NEAR(mean_with / mean_path, 1.0, 0.03);
  EXPECT_NEAR(mean_light / mean_path, 1.0, 0.03);
}

// Light tracing's camera share joins every diffuse vertex of a path whose first vertex is a
// delta one, not only the first (render/integrator.cpp): the light tracer never makes such a
// path, so the camera's hit of the lamp is the only other strategy at any depth. A room whose
// light all comes by way of a mirror strip on the ceiling (the lamp faces up inside a black
// shade): the strip throws it onto the floor by the right wall and onto that wall, and
// everything else, the floor and walls the camera sees in the back mirror among them, is lit
// by that caustic after one more diffuse bounce (camera -> back mirror -> floor -> wall ->
// strip -> lamp: the joins at the second diffuse vertex). Depth 5. Light tracing converges to
// bdpt without the joins (whose connections make these paths; the path tracer needs 2048 spp
// here to find the lamp by way of the strip at all), and the joins cut its noise.
TEST(ManifoldJoins, CausticsAfterADiffuseBounceSeenInAMirrorAreJoinedAtEveryVertex) {
  Scene s;
  const int grey = add_material(s, lambertian({0.5f, 0.5f, 0.5f}));
  add_quad(s, {-2, 0, 2}, {4, 0, 0}, {0, 0, -4}, grey);     // floor, faces +y
  add_quad(s, {-2, 0, 2}, {0, 0, -4}, {0, 2.2f, 0}, grey);  // left wall, faces +x
  add_quad(s, {2, 0, -2}, {0, 0, 4}, {0, 2.2f, 0}, grey);   // right wall, faces -x
  Material mirror;
  mirror.base_color = {1, 1, 1};
  mirror.metallic = 1;
  mirror.roughness = 0;
  const int chrome = add_material(s, mirror);
  add_quad(s, {0.4f, 2.2f, -2}, {0.8f, 0, 0}, {0, 0, 4}, chrome);  // ceiling strip, faces -y
  add_quad(s, {-2, 0, -1.2f}, {4, 0, 0}, {0, 2.2f, 0}, chrome);    // back wall, faces +z
  Material lamp;
  lamp.base_color = {0, 0, 0};
  lamp.emissive = {3, 3, 3};
  lamp.double_sided = false;
  add_quad(s, {-0.3f, 0.6f, 0.3f}, {0.6f, 0, 0}, {0, 0, -0.6f}, add_material(s, lamp));  // faces +y
  // A black shade around the lamp, as high as it is wide: its light leaves within 45 degrees
  // of straight up, onto the ceiling strip but onto no wall.
  const int black = add_material(s, lambertian({0, 0, 0}));
  add_quad(s, {0.3f, 0.6f, -0.3f}, {0, 0, 0.6f}, {0, 0.6f, 0}, black);
  add_quad(s, {-0.3f, 0.6f, 0.3f}, {0, 0, -0.6f}, {0, 0.6f, 0}, black);
  add_quad(s, {-0.3f, 0.6f, 0.3f}, {0.6f, 0, 0}, {0, 0.6f, 0}, black);
  add_quad(s, {0.3f, 0.6f, -0.3f}, {-0.6f, 0, 0}, {0, 0.6f, 0}, black);
  const Accel accel(s);
  const Camera camera{realistic_camera()};
  constexpr int kSeeds = 16;
  const auto blocks = [&](Integrator integrator, int spp, bool manifold) {
    return test::render_blocks(kSeeds, 5700, kBlock, [&](uint64_t seed) {
      RenderSettings r = joins_settings(integrator, seed, spp, manifold);
      r.max_depth = 5;
      return render_image(accel, camera, r).image;
    });
  };
  // The reference: bdpt without the manifold joins, whose connections make these paths (the
  // path tracer needs 2048 spp here to find the lamp by way of the strip at all).
  const test::BlockStats reference = blocks(Integrator::Bdpt, 32, false);
  const test::BlockStats light = blocks(Integrator::Light, 32, true),
                         light_alone = blocks(Integrator::Light, 32, false);
  double mean_reference = 0, mean_light = 0, variance_reference = 0, variance_light = 0, variance_alone = 0;
  for (size_t b = 0; b < reference.mean.size(); ++b) {
    EXPECT_LT(std::abs(test::block_z(light, reference, b)), 4.5)
        << "block " << b << ": bdpt " << reference.mean[b] << " +- " << reference.stderr_[b] << ", light "
        << light.mean[b] << " +- " << light.stderr_[b];
    mean_reference += reference.mean[b];
    mean_light += light.mean[b];
    variance_reference += reference.stderr_[b] * reference.stderr_[b];
    variance_light += light.stderr_[b] * light.stderr_[b];
    variance_alone += light_alone.stderr_[b] * light_alone.stderr_[b];
  }
  // The image's sum, by its own z-test (its relative standard error is about 13% here).
  EXPECT_GT(mean_reference, 0.0);
  EXPECT_LT(std::abs(mean_light - mean_reference), 4.5 * std::sqrt(variance_light + variance_reference))
      << "bdpt " << mean_reference << ", light " << mean_light;
  // The joins take the lamp found by hitting it out of the noise: a third of light tracing's
  // variance without them at these seeds (0.44 with the joins at the first diffuse vertex only).
  EXPECT_LT(variance_light, 0.5 * variance_alone) << variance_light << " against " << variance_alone;
}

// The lamp's images inside a glass sphere, reflected once or twice inside it (camera -> in ->
// inside ... -> out -> lamp: the highlights join's InternalReflection and
// TwoInternalReflections chains, depth 5): a lamp 30 cm across above and behind the camera
// lights a glass sphere in a black room, whose inside sends its light back toward the
// camera. The path tracer finds those images only by hitting the lamp. Light tracing and
// bdpt with the joins converge to its image, with a fraction of its noise at equal samples.
TEST(ManifoldJoins, TheLampsImagesReflectedInsideAGlassSphereConvergeToThePathTracersImage) {
  Scene s;
  // A black room: the sphere's caustic on a lit floor is a path the path tracer converges on
  // slowly too (light and bdpt agree there, 12% above its 256 spp), and not the subject here.
  const int black = add_material(s, lambertian({0, 0, 0}));
  add_quad(s, {-2, 0, 2}, {4, 0, 0}, {0, 0, -4}, black);     // floor, faces +y
  add_quad(s, {-2, 0, -1.5f}, {4, 0, 0}, {0, 3, 0}, black);  // back wall, faces +z
  test::add_smooth_sphere(s, {0.0, 0.6, 0.5}, 0.5, add_material(s, test::glass(0)), 64, 128);
  Material lamp;
  lamp.base_color = {0, 0, 0};
  lamp.emissive = {20, 18, 15};
  lamp.double_sided = false;
  add_quad(s, {0.05f, 2.2f, 3.6f}, {0.3f, 0, 0}, {0, 0, 0.3f}, add_material(s, lamp));  // faces -y
  const Accel accel(s);
  const Camera camera{realistic_camera()};
  constexpr int kSeeds = 16;
  const auto blocks = [&](Integrator integrator, int spp, bool manifold) {
    return test::render_blocks(kSeeds, 5900, kBlock, [&](uint64_t seed) {
      RenderSettings r = joins_settings(integrator, seed, spp, manifold);
      r.max_depth = 5;
      return render_image(accel, camera, r).image;
    });
  };
  const test::BlockStats path = blocks(Integrator::Path, 256, false), path_short = blocks(Integrator::Path, 16, false);
  const test::BlockStats light = blocks(Integrator::Light, 16, true), bdpt = blocks(Integrator::Bdpt, 16, true);
  double variance_path = 0, variance_light = 0, variance_bdpt = 0;
  for (size_t b = 0; b < path.mean.size(); ++b) {
    for (const auto& [name, other] : {std::pair{"light", &light}, {"bdpt", &bdpt}})
      EXPECT_LT(std::abs(test::block_z(*other, path, b)), 4.5)
          << "block " << b << ": path " << path.mean[b] << " +- " << path.stderr_[b] << ", " << name << " "
          << other->mean[b] << " +- " << other->stderr_[b];
    variance_path += path_short.stderr_[b] * path_short.stderr_[b];
    variance_light += light.stderr_[b] * light.stderr_[b];
    variance_bdpt += bdpt.stderr_[b] * bdpt.stderr_[b];
  }
  // Summed over the blocks, against the path tracer's at the same samples: x0.64 (light) and
  // x0.71 (bdpt) without these two chains, about x1e-4 with them.
  EXPECT_LT(variance_light, 0.01 * variance_path) << variance_light << " against " << variance_path;
  EXPECT_LT(variance_bdpt, 0.01 * variance_path) << variance_bdpt << " against " << variance_path;
}

TEST_P(ManifoldJoinsThrough, OneAndTwoThreadsGiveBitIdenticalImages) {
  const Scene scene = highlight_room();
  const Accel accel(scene);
  const Camera camera = GetParam().make();
  for (const Integrator integrator : {Integrator::Bdpt, Integrator::Light}) {
    SCOPED_TRACE(integrator == Integrator::Bdpt ? "bdpt" : "light");
    RenderSettings one = joins_settings(integrator, 3, 4, true), two = one;
    one.threads = 1;
    two.threads = 2;
    const RenderResult a = render_image(accel, camera, one), b = render_image(accel, camera, two);
    ASSERT_EQ(a.image.width, b.image.width);
    EXPECT_EQ(differing_pixels(a.image, b.image), 0u);
    // The joins changed the image: it differs from bdpt without them.
    RenderSettings off = one;
    off.manifold_joins = false;
    const RenderResult c = render_image(accel, camera, off);
    EXPECT_GT(differing_pixels(a.image, c.image), 0u);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Cameras, ManifoldJoinsThrough,
    ::testing::Values(CameraCase{"DoubleGauss", [] { return Camera{realistic_camera()}; }},
                      CameraCase{"ThinLens", [] { return Camera{thin_lens_camera()}; }},
                      CameraCase{"Pinhole", [] { return Camera{make_pinhole(kFrom, kAt, 0.45, kSize, kSize)}; }}),
    [](const ::testing::TestParamInfo<CameraCase>& info) { return std::string(info.param.name); });

}  // namespace
}  // namespace lr
