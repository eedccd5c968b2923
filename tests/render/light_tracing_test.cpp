// Light tracing (issue 21): the light tracer converges to the path tracer's image through
// the three cameras, reproduces the flux a point source sends through the lens's entrance
// pupil, and is deterministic across threads; joins to the realistic camera land where
// film -> scene rays start.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <numbers>
#include <vector>

#include "block_stats.h"
#include "camera/camera_factory.h"
#include "camera/camera_importance.h"
#include "core/rng.h"
#include "lens_files/lens_file.h"
#include "lens_files/table_file.h"
#include "light_scenes.h"
#include "optics/lens_analysis.h"
#include "optics/lens_system.h"
#include "pupils/entrance_pupil.h"
#include "render/renderer.h"
#include "scene/accel.h"
#include "scene/load_scene.h"
#include "test_scenes.h"

namespace lr {
namespace {

using test::add_material;
using test::add_quad;
using test::add_sphere;
using test::lambertian;
using test::make_pinhole;
using namespace light_test;

TEST(LightTracing, ConvergesToThePathTracersImageThroughAPinhole) {
  expect_same_image(Integrator::Light, make_pinhole(kFrom, kAt, 0.45, kSize, kSize), 8, 8);
}

TEST(LightTracing, ConvergesToThePathTracersImageThroughAThinLens) {
  expect_same_image(Integrator::Light, thin_lens_camera(), 8, 8);
}

TEST(LightTracing, ConvergesToThePathTracersImageThroughTheDoubleGauss) {
  expect_same_image(Integrator::Light, realistic_camera(), 8, 16);
}

TEST(LightTracing, MirrorGlassAndEnvironmentConvergeThroughAThinLens) {
  expect_same_image(Integrator::Light, thin_lens_camera(), 16, 16, specular_room());
}

TEST(LightTracing, MirrorGlassAndEnvironmentConvergeThroughTheDoubleGauss) {
  expect_same_image(Integrator::Light, realistic_camera(), 16, 16, specular_room());
}

// The Cornell box, diffuse, through the double Gauss (light and bdpt).
TEST(LightTracing, ADiffuseCornellBoxConvergesThroughTheDoubleGauss) {
  expect_same_image(Integrator::Light, realistic_camera(), 8, 8, cornell_box());
}
TEST(Bdpt, ADiffuseCornellBoxConvergesThroughTheDoubleGauss) {
  expect_same_image(Integrator::Bdpt, realistic_camera(), 8, 4, cornell_box());
}

// A textured glTF (scenes/dof.gltf: base-colour textures on metal-rough materials, lit by its
// sun and environment) through a pinhole at the file's own camera pose, shrunk to a window on
// its middle: light and bdpt converge to the path tracer's image.
TEST(LightTracing, TheTexturedDepthOfFieldSceneConvergesInLightAndBdpt) {
  const Scene scene = load_scene("scenes/dof.gltf");
  ASSERT_FALSE(scene.cameras.empty());
  ASSERT_FALSE(scene.textures.empty());
  PinholeCamera camera = make_pinhole(kFrom, kAt, 0.2, kSize, kSize);
  camera.world_from_camera = scene.cameras[0].world_from_camera;
  for (const Integrator integrator : {Integrator::Light, Integrator::Bdpt}) {
    SCOPED_TRACE(integrator_name(integrator));
    expect_same_image(integrator, camera, 8, integrator == Integrator::Bdpt ? 4 : 8, scene);
  }
}

// A fisheye: the room with the mirror, the glass and the environment, rays far off the axis
// through the strongly curved front element (bdpt's test of the same name, bdpt_test.cpp).
TEST(LightTracing, MirrorGlassAndEnvironmentConvergeThroughAFisheye) {
  expect_same_image(Integrator::Light, fisheye_camera(), 16, 16, specular_room());
}

// The white furnace (bdpt_test.cpp): a Lambertian sphere of albedo a under a constant
// environment L reflects a L; light paths start on the disk beyond the scene.
TEST(LightTracing, ASphereInAWhiteFurnaceReflectsItsAlbedo) { expect_white_furnace(Integrator::Light); }

// A patent lens with its glasses' dispersion (the spectral camera: each path at its own
// wavelength, the lens traced at it both ways) behind a 6-blade iris at f/2.8.
TEST(LightTracing, ConvergesThroughADispersivePatentLensBehindASixBladeIris) {
  auto lens =
      std::make_shared<LensSystem>(load_lens_file("lenses/patents/1953-angenieux-double-gauss-us2701982.dat"), 60.0);
  ASSERT_TRUE(lens->is_dispersive());
  lens->set_film_distance_mm(film_distance_for_focus(*lens, 3.5));
  lens->set_stop_diameter_mm(stop_diameter_for_f_number(*lens, 2.8));
  lens->set_iris({.blades = 6, .rotation_deg = 10, .curvature = 0}, nullptr);
  FilmGeometry film;
  film.width_px = film.height_px = kSize;
  film.diagonal_mm = 50;
  RealisticCamera camera =
      make_realistic_camera(Mat4::look_at(kFrom, kAt, {0, 1, 0}), lens, film, LensSampling::RearElement);
  add_entrance_pupil_bounds(camera);
  ASSERT_TRUE(camera.spectral);
  // The path tracer at 64 spp: its caustics in this room put its image mean 2.5% (one
  // standard deviation over base seeds) from the limit at 16 spp, which alone would fail the
  // 3% test on the means one time in four; at 64 spp it is 1.1%.
  expect_same_image(Integrator::Light, camera, 64, 16, specular_room());
}

// Flare (issue 26): a white card in view of the double Gauss, lit only by a lamp through a
// mirror ceiling (the lamp faces the mirror, out of view), nothing else in view, two
// reflections inside the lens. The card's light is the light tracer's (its first bounce is
// the mirror's delta lobe: light -> mirror -> card, joined to the camera through the lens,
// the joins drawing ghost paths too) and the path tracer's (camera -> card -> mirror ->
// lamp by BSDF sampling, the camera rays reflecting inside the lens); nothing of it is the
// light tracer's camera share. Away from the card's image the film sees only its ghosts
// (without reflections those blocks are exactly 0). The two images agree block for block
// (ghost blocks included) and over the ghost blocks together, where the ghost light stands
// well above the noise (so the test does test the ghosts).
Scene flare_scene() {
  Scene s;
  Material lamp;
  lamp.base_color = {0, 0, 0};
  lamp.emissive = {60, 57, 45};
  lamp.double_sided = false;
  Material mirror;
  mirror.base_color = {1, 1, 1};
  mirror.metallic = 1;
  mirror.roughness = 0;
  add_quad(s, {-1.1f, 2.1f, -2}, {0.5f, 0, 0}, {0, 0.5f, 0},
           add_material(s, lambertian({0.8f, 0.8f, 0.8f})));                    // card, faces +z
  add_quad(s, {-3, 4, -3}, {6, 0, 0}, {0, 0, 6}, add_material(s, mirror));      // ceiling, faces -y
  add_quad(s, {-1.5f, 3, 3.3f}, {3, 0, 0}, {0, 0, -3}, add_material(s, lamp));  // faces +y, toward the mirror
  return s;
}

RealisticCamera flare_camera(int reflections) {
  auto lens = std::make_shared<LensSystem>(load_lens_file("lenses/dgauss.dat"), 36.36);
  lens->set_film_distance_mm(film_distance_for_focus(*lens, 5.5));
  lens->set_reflections({.max_reflections = reflections, .sensor_reflectance = 0, .default_coating = {}});
  FilmGeometry film;
  film.width_px = kSize;
  film.height_px = kSize;
  film.diagonal_mm = 30;
  RealisticCamera camera = make_realistic_camera(Mat4::look_at({0, 1.5, 3.5}, {-0.2, 1.8, -2}, {0, 1, 0}), lens, film,
                                                 LensSampling::RearElement);
  add_entrance_pupil_bounds(camera);
  return camera;
}

TEST(LightTracing, FlareGhostsThroughTheDoubleGaussMatchThePathTracerInLightAndBdpt) {
  const Scene scene = flare_scene();
  const Accel accel(scene);
  constexpr int kSeeds = 16;
  const auto blocks = [&](const Camera& camera, Integrator integrator, int spp) {
    return test::render_blocks(kSeeds, 9100, kBlock, [&](uint64_t seed) {
      return render_image(accel, camera, settings(integrator, seed, spp)).image;
    });
  };
  const test::BlockStats direct = blocks(flare_camera(0), Integrator::Path, 4);
  const RealisticCamera camera = flare_camera(2);
  const test::BlockStats path = blocks(camera, Integrator::Path, 128);
  // bdpt: its camera paths reflect inside the lens as the path tracer's do, its t = 1 joins
  // as the light tracer's; the weights compare the strategies along each path's own lens path.
  for (const auto& [integrator, spp] : {std::pair{Integrator::Light, 128}, std::pair{Integrator::Bdpt, 64}}) {
    SCOPED_TRACE(integrator_name(integrator));
    const test::BlockStats other = blocks(camera, integrator, spp);
    int ghost_blocks = 0;
    double ghost_path = 0, ghost_other = 0, var_path = 0, var_other = 0;  // summed over the ghost blocks
    for (size_t b = 0; b < path.mean.size(); ++b) {
      EXPECT_LT(std::abs(test::block_z(other, path, b)), 4.5)
          << "block " << b << ": path " << path.mean[b] << " +- " << path.stderr_[b] << ", other " << other.mean[b]
          << " +- " << other.stderr_[b];
      if (direct.mean[b] > 0) continue;  // the card's direct image reaches the block
      ++ghost_blocks;
      ghost_path += path.mean[b], ghost_other += other.mean[b];
      var_path += path.stderr_[b] * path.stderr_[b], var_other += other.stderr_[b] * other.stderr_[b];
    }
    EXPECT_GE(ghost_blocks, 10);
    // All ghost blocks together: the same light within noise, each estimate far above its noise.
    EXPECT_LT(std::abs(ghost_other - ghost_path) / std::sqrt(var_path + var_other), 4.5)
        << "ghosts: path " << ghost_path << " +- " << std::sqrt(var_path) << ", other " << ghost_other << " +- "
        << std::sqrt(var_other);
    EXPECT_GT(ghost_path, 8 * std::sqrt(var_path));
    EXPECT_GT(ghost_other, 8 * std::sqrt(var_other));
  }
}

// A lamp in view through the reflecting double Gauss (issue 26), nothing else in the scene:
// away from its direct image the film sees its ghosts only. The path tracer finds them when a
// camera ray, after two reflections inside the lens, happens to leave toward the lamp; bdpt
// also joins every light path's first vertex (on the lamp) to the camera through the lens
// (s = 1, t = 1) along every ghost path at once. The two agree block for block and over the
// ghost blocks, and bdpt's ghosts at 1/32 of the samples have under 1/4 of the path tracer's
// variance (x128 less per sample; measured x3400).
// (A square lamp facing +z, its lower left corner and its side given.)
Scene lamp_in_view_scene(Vec3f corner = {-0.45f, 1.75f, -2}, float side = 0.25f) {
  Scene scene;
  Material lamp;
  lamp.base_color = {0, 0, 0};
  lamp.emissive = {40, 36, 30};
  lamp.double_sided = false;
  add_quad(scene, corner, {side, 0, 0}, {0, side, 0}, add_material(scene, lamp));
  return scene;
}

// A lamp 10 cm across seen directly, 5.6 m away, out of focus (both cameras focus nearer),
// with no lens reflections: light tracing joins each light path's point on the lamp to the
// camera (bdpt's s = 1, t = 1), weighted by the power heuristic against the camera rays that
// hit it. The image agrees with the path tracer's block for block, and over the blocks of the
// lamp's image the joins at a quarter of the samples have under 1/16 of the variance of the
// camera rays alone (measured: 1/480 through the double Gauss, far less through the thin lens,
// where nearly every join lands in the lamp's block).
TEST(LightTracing, ALampSeenDirectlyIsJoinedToTheCameraAndMatchesThePathTracer) {
  const Scene scene = lamp_in_view_scene({-0.66f, 0.87f, -2}, 0.1f);
  const Accel accel(scene);
  constexpr int kSeeds = 16;
  for (const auto& named :
       {std::pair{"double Gauss", Camera{realistic_camera()}}, {"thin lens", Camera{thin_lens_camera()}}}) {
    SCOPED_TRACE(named.first);
    const Camera& camera = named.second;  // (a structured binding: clang 14 cannot capture it)
    const auto blocks = [&](Integrator integrator, int spp) {
      return test::render_blocks(kSeeds, 9400, kBlock, [&](uint64_t seed) {
        return render_image(accel, camera, settings(integrator, seed, spp)).image;
      });
    };
    const test::BlockStats path = blocks(Integrator::Path, 64), light = blocks(Integrator::Light, 16);
    int lamp_blocks = 0;
    double var_path = 0, var_light = 0;
    for (size_t b = 0; b < path.mean.size(); ++b) {
      EXPECT_LT(std::abs(test::block_z(light, path, b)), 4.5)
          << "block " << b << ": path " << path.mean[b] << " +- " << path.stderr_[b] << ", light " << light.mean[b]
          << " +- " << light.stderr_[b];
      if (!(path.mean[b] > 0)) continue;
      ++lamp_blocks;
      var_path += path.stderr_[b] * path.stderr_[b], var_light += light.stderr_[b] * light.stderr_[b];
    }
    EXPECT_GE(lamp_blocks, 1);
    EXPECT_LT(16 * var_light, var_path) << "light at 16 spp against path at 64 spp";
  }
}

TEST(Bdpt, GhostsOfALampInViewMatchThePathTracerWithFarLessNoise) {
  const Scene scene = lamp_in_view_scene();
  const Accel accel(scene);
  constexpr int kSeeds = 16;
  const auto blocks = [&](const Camera& camera, Integrator integrator, int spp) {
    return test::render_blocks(kSeeds, 9300, kBlock, [&](uint64_t seed) {
      return render_image(accel, camera, settings(integrator, seed, spp)).image;
    });
  };
  const test::BlockStats direct = blocks(flare_camera(0), Integrator::Path, 4);
  const RealisticCamera camera = flare_camera(2);
  const test::BlockStats path = blocks(camera, Integrator::Path, 256), bdpt = blocks(camera, Integrator::Bdpt, 8);
  int ghost_blocks = 0;
  double ghost_path = 0, ghost_bdpt = 0, var_path = 0, var_bdpt = 0;
  for (size_t b = 0; b < path.mean.size(); ++b) {
    EXPECT_LT(std::abs(test::block_z(bdpt, path, b)), 4.5)
        << "block " << b << ": path " << path.mean[b] << " +- " << path.stderr_[b] << ", bdpt " << bdpt.mean[b]
        << " +- " << bdpt.stderr_[b];
    if (direct.mean[b] > 0) continue;
    ++ghost_blocks;
    ghost_path += path.mean[b], ghost_bdpt += bdpt.mean[b];
    var_path += path.stderr_[b] * path.stderr_[b], var_bdpt += bdpt.stderr_[b] * bdpt.stderr_[b];
  }
  EXPECT_GE(ghost_blocks, 10);
  EXPECT_LT(std::abs(ghost_bdpt - ghost_path) / std::sqrt(var_path + var_bdpt), 4.5)
      << "ghosts: path " << ghost_path << " +- " << std::sqrt(var_path) << ", bdpt " << ghost_bdpt << " +- "
      << std::sqrt(var_bdpt);
  EXPECT_GT(ghost_bdpt, 8 * std::sqrt(var_bdpt));
  EXPECT_LT(4 * var_bdpt, var_path) << "bdpt at 8 spp against path at 256 spp";
}

// A point light under a mirror ceiling lights a diffuse floor twice: directly (the camera's
// share: next-event estimation) and by its mirror image 2H - h above the floor (the light
// tracer's: light -> mirror -> floor -> camera, which no camera path can find). A pinhole
// looking down at the floor sees radiance albedo / pi (I h / d1^3 + I (2H - h) / d2^3), d1
// and d2 the distances from the floor point to the light and to its image (a white mirror:
// Schlick's Fresnel is 1 for base colour 1). --max-depth 3 keeps the paths to those two.
// Light tracing and bidirectional path tracing (which joins the same light paths) both.
void expect_point_light_and_its_mirror_image(Integrator integrator) {
  SCOPED_TRACE(integrator_name(integrator));
  Scene s;
  constexpr float kAlbedo = 0.5f, kCeiling = 1.2f, kLightHeight = 0.9f, kIntensity = 2.0f;
  const int floor = add_material(s, lambertian({kAlbedo, kAlbedo, kAlbedo}));
  Material mirror;
  mirror.base_color = {1, 1, 1};
  mirror.metallic = 1;
  mirror.roughness = 0;
  const int ceiling = add_material(s, mirror);
  add_quad(s, {-30, 0, 30}, {60, 0, 0}, {0, 0, -60}, floor);           // faces +y
  add_quad(s, {-30, kCeiling, -30}, {60, 0, 0}, {0, 0, 60}, ceiling);  // faces -y
  PunctualLight point;
  point.type = PunctualLight::Type::Point;
  point.intensity = kIntensity;
  point.position = {0, kLightHeight, 0};
  s.lights.push_back(point);
  const Accel accel(s);
  const Vec3d from{0, 1.0, 1.5}, at{0, 0, 0};
  const PinholeCamera camera = make_pinhole(from, at, 0.3, kSize, kSize);
  RenderSettings rs = settings(integrator, 5, 256);
  rs.max_depth = 3;
  const RenderResult r = render_image(accel, camera, rs);
  rs.integrator = Integrator::Path;
  const RenderResult direct_only = render_image(accel, camera, rs);
  // The floor point under each pixel centre.
  double rendered = 0, expected = 0, path_rendered = 0, expected_direct = 0;
  for (int y = 8; y < 24; ++y)
    for (int x = 8; x < 24; ++x) {
      const std::optional<CameraRay> ray = generate_ray(Camera(camera), {{x + 0.5, y + 0.5}, {0.5, 0.5}});
      ASSERT_TRUE(ray && ray->direction.y < 0);
      const double t = -double(ray->origin.y) / ray->direction.y;
      const double px = ray->origin.x + t * ray->direction.x, pz = ray->origin.z + t * ray->direction.z;
      const double r2 = px * px + pz * pz;
      const double d1 = std::sqrt(r2 + kLightHeight * kLightHeight);
      const double h2 = 2 * kCeiling - kLightHeight, d2 = std::sqrt(r2 + h2 * h2);
      const double direct = kAlbedo / std::numbers::pi * kIntensity * kLightHeight / (d1 * d1 * d1);
      expected_direct += direct;
      expected += direct + kAlbedo / std::numbers::pi * kIntensity * h2 / (d2 * d2 * d2);
      rendered += r.image.at(x, y).x;
      path_rendered += direct_only.image.at(x, y).x;
    }
  EXPECT_NEAR(rendered / expected, 1.0, 0.03) << "light " << rendered << ", expected " << expected;
  // The path tracer alone finds the direct light only.
  EXPECT_NEAR(path_rendered / expected_direct, 1.0, 0.03);
  EXPECT_LT(path_rendered, 0.85 * rendered);  // the image source gives about a quarter
}

TEST(LightTracing, PointLightUnderAMirrorCeilingLightsTheFloorTwiceAsTheImageSourceSays) {
  expect_point_light_and_its_mirror_image(Integrator::Light);
}
TEST(Bdpt, PointLightUnderAMirrorCeilingLightsTheFloorTwiceAsTheImageSourceSays) {
  expect_point_light_and_its_mirror_image(Integrator::Bdpt);
}

// Sunlight (a directional light of irradiance E, travelling down at 45 degrees) reflected
// by a white mirror floor lights the underside of a diffuse ceiling, which the sun itself
// cannot reach: radiance albedo / pi E cos 45. Only light paths find it (the camera's
// share cannot hit a direction); they start on a disk beyond the scene.
void expect_sun_off_a_mirror_floor(Integrator integrator) {
  SCOPED_TRACE(integrator_name(integrator));
  Scene s;
  constexpr float kAlbedo = 0.6f, kIrradiance = 3.0f;
  const int white = add_material(s, lambertian({kAlbedo, kAlbedo, kAlbedo}));
  Material mirror;
  mirror.base_color = {1, 1, 1};
  mirror.metallic = 1;
  mirror.roughness = 0;
  add_quad(s, {-4, 0, 2}, {8, 0, 0}, {0, 0, -4}, add_material(s, mirror));  // faces +y
  // The ceiling spans x in [0, 1.5] at y = 1, facing -y. Light reaching its underside at x
  // left the mirror at x - 1 and crossed y = 1 at x - 2 < 0: past the ceiling's edge.
  add_quad(s, {0, 1, -2}, {1.5f, 0, 0}, {0, 0, 4}, white);
  PunctualLight sun;
  sun.type = PunctualLight::Type::Directional;
  sun.intensity = kIrradiance;
  sun.direction = normalize(Vec3f{1, -1, 0});
  s.lights.push_back(sun);
  const Accel accel(s);
  const PinholeCamera camera = make_pinhole({1.1, 0.4, 0.8}, {1.1, 1.0, 0}, 0.2, kSize, kSize);
  RenderSettings rs = settings(integrator, 9, 64);
  rs.max_depth = 3;
  const RenderResult r = render_image(accel, camera, rs);
  rs.integrator = Integrator::Path;
  const RenderResult path = render_image(accel, camera, rs);
  double rendered = 0, path_rendered = 0;
  for (int y = 0; y < kSize; ++y)
    for (int x = 0; x < kSize; ++x) {
      rendered += r.image.at(x, y).y / double(kSize * kSize);
      path_rendered += path.image.at(x, y).y / double(kSize * kSize);
    }
  const double expected = kAlbedo / std::numbers::pi * kIrradiance * std::sqrt(0.5);
  EXPECT_NEAR(rendered / expected, 1.0, 0.03) << "light " << rendered << ", expected " << expected;
  EXPECT_EQ(path_rendered, 0.0);
}

TEST(LightTracing, SunReflectedByAMirrorFloorLightsACeilingFromBelow) {
  expect_sun_off_a_mirror_floor(Integrator::Light);
}
TEST(Bdpt, SunReflectedByAMirrorFloorLightsACeilingFromBelow) { expect_sun_off_a_mirror_floor(Integrator::Bdpt); }

// The join to the realistic camera measures the solid angle of the entrance pupil: from a
// point y on the axis, D in front of the entrance pupil of radius a, the rays that pass the
// lens fill the cone of the pupil, Omega = 2 pi (1 - D / sqrt(D^2 + a^2)). The join's weight
// is T cos(theta_p) / (pdf_p r^2 A_pix): its mean over lens samples, times A_pix, is that
// solid angle (mm^2 of the front plane over m^2 of r^2: 1e6 sr per unit). The lens is
// stopped down to f/8, where the real pupil is the paraxial one to well under 1%.
TEST(LightTracing, JoinsFromAnAxialPointMeasureTheEntrancePupilsSolidAngle) {
  auto lens = std::make_shared<LensSystem>(load_lens_file("lenses/dgauss.dat"), 36.36);
  lens->set_stop_diameter_mm(stop_diameter_for_f_number(*lens, 8.0));
  const ParaxialProperties para = compute_paraxial_properties(*lens);
  constexpr double kDistanceMm = 5000;  // from the front vertex
  lens->set_film_distance_mm(film_distance_for_focus(*lens, (kDistanceMm + lens->front_z_mm()) * 1e-3));
  FilmGeometry film;
  film.width_px = film.height_px = 64;
  film.diagonal_mm = 4;
  const Camera camera = make_realistic_camera(Mat4::identity(), lens, film, LensSampling::RearElement);
  const CameraImportance importance(camera);
  const Vec3f y{0, 0, -float((lens->front_z_mm() + kDistanceMm) * 1e-3)};
  const double pixel_area_mm2 = film.width_mm() * film.height_mm() / (64.0 * 64.0);
  constexpr int kN = 400000;
  Pcg32 rng(17);
  double sum = 0;
  int passed = 0;
  for (int i = 0; i < kN; ++i)
    if (const auto c = importance.connect(y, {rng.next_double(), rng.next_double()}, kWavelengthD_nm)) {
      sum += c->weight;
      ++passed;
    }
  const double omega = sum / kN * pixel_area_mm2 * 1e-6;
  // The entrance pupil lies entrance_pupil_position_mm behind the front vertex.
  const double d_mm = kDistanceMm + para.entrance_pupil_position_mm;
  const double a_mm = 0.5 * para.entrance_pupil_diameter_mm;
  const double expected = 2.0 * std::numbers::pi * (1.0 - d_mm / std::sqrt(d_mm * d_mm + a_mm * a_mm));
  // ~4% of the front-plane samples pass at f/8: ~16,000, a 0.8% standard error.
  EXPECT_NEAR(omega / expected, 1.0, 0.035) << "solid angle " << omega << " sr, expected " << expected;
  EXPECT_GT(passed, 1000);
}

void expect_one_and_two_threads_bit_identical(Integrator integrator, const Scene& scene, const Camera& camera,
                                              int spp = 4) {
  SCOPED_TRACE(integrator_name(integrator));
  const Accel accel(scene);
  RenderSettings one = settings(integrator, 3, spp), two = one;
  one.threads = 1;
  two.threads = 2;
  const RenderResult a = render_image(accel, camera, one), b = render_image(accel, camera, two);
  ASSERT_EQ(a.image.width, b.image.width);
  EXPECT_EQ(differing_pixels(a.image, b.image), 0u);
}

TEST(LightTracing, OneAndTwoThreadsGiveBitIdenticalImages) {
  expect_one_and_two_threads_bit_identical(Integrator::Light, specular_room(), realistic_camera());
}
TEST(Bdpt, OneAndTwoThreadsGiveBitIdenticalImages) {
  expect_one_and_two_threads_bit_identical(Integrator::Bdpt, specular_room(), realistic_camera());
}
// With lens reflections (flare): each camera ray's lens path is retraced for its density, and
// the lamp's joins trace every ghost.
TEST(Bdpt, WithLensReflectionsOneAndTwoThreadsGiveBitIdenticalImages) {
  expect_one_and_two_threads_bit_identical(Integrator::Bdpt, lamp_in_view_scene(), flare_camera(2), 4);
}

// The entrance-pupil bounds make many more joins pass from points in the field of the
// double Gauss (full frame, focused at 3 m), fully open and at f/8, on the axis and toward
// the corners, and keep every join that passes: the same mean weight as joins drawn over
// the whole enclosing disk, within 4 standard errors.
TEST(LightTracing, JoinsThroughTheEntrancePupilBoundsMostlyPassAndLoseNothing) {
  for (const double f_number : {0.0, 8.0}) {
    auto lens = std::make_shared<LensSystem>(load_lens_file("lenses/dgauss.dat"), 36.36);
    if (f_number > 0) lens->set_stop_diameter_mm(stop_diameter_for_f_number(*lens, f_number));
    lens->set_film_distance_mm(film_distance_for_focus(*lens, 3.0));
    FilmGeometry film;
    film.width_px = 36;
    film.height_px = 24;
    const Camera camera = make_realistic_camera(Mat4::identity(), lens, film, LensSampling::RearElement);
    const CameraImportance bounded(camera), plain(camera, false);
    // Directions toward 0%, 40% and 80% of the half-diagonal (half-angle ~23 degrees).
    for (const double tan_field : {0.0, 0.17, 0.34}) {
      SCOPED_TRACE("f/" + std::to_string(f_number) + ", tan " + std::to_string(tan_field));
      const Vec3f y{float(3.0 * tan_field * 0.8), float(3.0 * tan_field * 0.6), -3.0f};
      constexpr int kN = 100000;
      Pcg32 rng(23);
      int passed = 0, passed_plain = 0;
      double sum_bounded = 0, sum2_bounded = 0, sum_plain = 0, sum2_plain = 0;
      for (int i = 0; i < kN; ++i) {
        if (const auto c = bounded.connect(y, {rng.next_double(), rng.next_double()}, kWavelengthD_nm)) {
          ++passed;
          sum_bounded += c->weight, sum2_bounded += c->weight * c->weight;
        }
        if (const auto c = plain.connect(y, {rng.next_double(), rng.next_double()}, kWavelengthD_nm)) {
          ++passed_plain;
          sum_plain += c->weight, sum2_plain += c->weight * c->weight;
        }
      }
      const double m_b = sum_bounded / kN, m_p = sum_plain / kN;
      const double se = std::sqrt((sum2_bounded / kN - m_b * m_b) / kN + (sum2_plain / kN - m_p * m_p) / kN);
      ASSERT_GT(m_p, 0.0);
      EXPECT_LT(std::abs(m_b - m_p), 4 * se) << "bounded " << m_b << ", plain " << m_p;
      // Measured: fully open 97.7%, 88.8%, 82.4% (toward the corners the vignetted pupil is
      // a cat's eye, the intersection of the bins' disk pairs; one disk passed 67% and 44%
      // there); f/8 81.8%, 83.0%, 86.1%, where the enclosing disk passes 6%.
      EXPECT_GT(double(passed) / kN, 0.80) << "plain " << double(passed_plain) / kN;
      EXPECT_GE(passed, passed_plain * 99 / 100);
      if (f_number == 8.0) {
        EXPECT_GT(passed, 5 * passed_plain);
      }
    }
  }
}

// The joins' bounds hold only the lines that land on the film's circumscribed circle
// (EntrancePupilBounds' film radius). Toward the film's corner, where part of a point's
// light lands beside the film, nothing that lands on it is lost: the same mean weight as
// joins over the whole enclosing disk, within 4 standard errors; and from a point well
// beyond the film's field neither finds any.
TEST(LightTracing, JoinBoundsKeepEveryJoinThatLandsOnTheFilmAtItsCorner) {
  auto lens = std::make_shared<LensSystem>(load_lens_file("lenses/dgauss.dat"), 36.36);
  lens->set_film_distance_mm(film_distance_for_focus(*lens, 3.0));
  FilmGeometry film;
  film.width_px = 36;
  film.height_px = 24;
  film.diagonal_mm = 30;  // inside the lens's field, which light passes far beyond the corner
  const Camera camera = make_realistic_camera(Mat4::identity(), lens, film, LensSampling::RearElement);
  const CameraImportance bounded(camera), plain(camera, false);
  // The corner's chief ray: tan 0.29 (15 mm over the film distance, ~51 mm).
  // A point at 0.6 m (its blur spot some 2 mm across): at 80%, 90% and 95% of the corner's
  // direction the spot reaches past the corner (measured: 48%, 29% and 3% of the plain
  // joins land on the film where 66%, 42% and 5% of the bounded ones do).
  for (const double share : {0.8, 0.9, 0.95, 1.5}) {
    SCOPED_TRACE("share of the half-diagonal " + std::to_string(share));
    const double tan_field = 0.29 * share;
    const Vec3f y{float(0.6 * tan_field * 0.8321), float(0.6 * tan_field * 0.5547), -0.6f};  // the corner's azimuth
    constexpr int kN = 100000;
    Pcg32 rng(29);
    int passed = 0, passed_plain = 0;
    double sum_bounded = 0, sum2_bounded = 0, sum_plain = 0, sum2_plain = 0;
    for (int i = 0; i < kN; ++i) {
      if (const auto c = bounded.connect(y, {rng.next_double(), rng.next_double()}, kWavelengthD_nm)) {
        ++passed;
        sum_bounded += c->weight, sum2_bounded += c->weight * c->weight;
      }
      if (const auto c = plain.connect(y, {rng.next_double(), rng.next_double()}, kWavelengthD_nm)) {
        ++passed_plain;
        sum_plain += c->weight, sum2_plain += c->weight * c->weight;
      }
    }
    const double m_b = sum_bounded / kN, m_p = sum_plain / kN;
    const double se = std::sqrt((sum2_bounded / kN - m_b * m_b) / kN + (sum2_plain / kN - m_p * m_p) / kN);
    if (share > 1.2) {
      EXPECT_EQ(passed, 0);
      EXPECT_EQ(passed_plain, 0);
      continue;
    }
    ASSERT_GT(m_p, 0.0);
    EXPECT_LT(std::abs(m_b - m_p), 4 * se) << "bounded " << m_b << ", plain " << m_p;
    EXPECT_GE(passed, passed_plain);
  }
}

// A film -> scene ray through the double Gauss, followed back from a scene point on it by
// the scene -> film tracer, lands on the film point it started from.
TEST(LightTracing, SceneToFilmTraceReturnsToTheFilmPoint) {
  const RealisticCamera camera = realistic_camera();
  Pcg32 rng(11);
  int passed = 0;
  for (int i = 0; i < 2000; ++i) {
    const Vec2d film_point{(rng.next_double() - 0.5) * 20, (rng.next_double() - 0.5) * 14};
    const auto out = generate_lens_ray(camera, film_point, {rng.next_double(), rng.next_double()});
    if (!out) continue;
    ++passed;
    const Vec3d y = out->ray.origin + out->ray.direction * (500.0 + 3000.0 * rng.next_double());
    LensRay back;
    const TraceOutcome t = camera.lens->trace_from_scene({y, -out->ray.direction}, &back);
    ASSERT_TRUE(t.passed()) << "ray " << i;
    const double s = -back.origin.z / back.direction.z;
    EXPECT_NEAR(back.origin.x + s * back.direction.x, film_point.x, 1e-6) << "ray " << i;
    EXPECT_NEAR(back.origin.y + s * back.direction.y, film_point.y, 1e-6) << "ray " << i;
  }
  EXPECT_GT(passed, 500);
}

}  // namespace
}  // namespace lr

namespace lr {
namespace {

// The entrance-pupil bounds hold every front-plane point whose line from y passes the lens:
// brute force, 40,000 points uniform over the enclosing disk (the exact bound) per scene
// point, for a thin singlet with its stop behind it, the double Gauss at f/2.8 and fully
// open, and the fisheye; scene points on the axis and off it, near and far.
TEST(LightTracing, EntrancePupilBoundsHoldEveryPassingPoint) {
  struct Case {
    const char* name;
    std::shared_ptr<LensSystem> lens;
  };
  std::vector<Case> cases;
  cases.push_back({"singlet f/17", std::make_shared<LensSystem>(
                                       parse_lens_text("50 1 1.5 10\n-50 0.1 1 10\n0 0 0 3\n", "singlet.dat"), 50.0)});
  auto dgauss = std::make_shared<LensSystem>(load_lens_file("lenses/dgauss.dat"), 36.36);
  cases.push_back({"double Gauss open", dgauss});
  auto dgauss28 = std::make_shared<LensSystem>(*dgauss);
  dgauss28->set_stop_diameter_mm(stop_diameter_for_f_number(*dgauss28, 2.8));
  cases.push_back({"double Gauss f/2.8", dgauss28});
  cases.push_back({"fisheye", std::make_shared<LensSystem>(load_lens_file("lenses/fisheye.16mm.dat"), 20.0)});
  for (Case& c : cases) {
    c.lens->set_film_distance_mm(film_distance_for_focus(*c.lens, 1.0));
    FilmGeometry film;
    film.width_px = film.height_px = 32;
    const Camera camera = make_realistic_camera(Mat4::identity(), c.lens, film, LensSampling::RearElement);
    const CameraImportance bounded(camera), plain(camera, false);
    for (const Vec3f y : {Vec3f{0, 0, -0.3f}, Vec3f{0, 0, -20}, Vec3f{0.1f, 0.05f, -0.4f}, Vec3f{1.0f, -0.6f, -3},
                          Vec3f{0.82f, 0.61f, -3}, Vec3f{-0.45f, 0.3f, -1.2f}}) {
      SCOPED_TRACE(std::string(c.name) + " from (" + std::to_string(y.x) + ", " + std::to_string(y.y) + ", " +
                   std::to_string(y.z) + ")");
      Pcg32 rng(41);
      constexpr int kN = 40000;
      int passed = 0, outside = 0;
      double sum_bounded = 0, sum_plain = 0;
      for (int i = 0; i < kN; ++i) {
        if (const auto j = plain.connect(y, {rng.next_double(), rng.next_double()}, kWavelengthD_nm)) {
          ++passed;
          sum_plain += j->weight;
          // The bounded joins' region holds the front-plane point of every passing line (else
          // its density there is infinite: it never draws it).
          outside += !std::isfinite(bounded.pdf_direction(j->camera_point, y, kWavelengthD_nm));
        }
        if (const auto j = bounded.connect(y, {rng.next_double(), rng.next_double()}, kWavelengthD_nm))
          sum_bounded += j->weight;
      }
      if (passed < 50) continue;  // (nothing of this point reaches the film)
      // Each sum estimates the same integral (the film area the point's light reaches); a
      // bound that cut off passing points would come out smaller.
      EXPECT_NEAR(sum_bounded / sum_plain, 1.0, 4.0 / std::sqrt(double(passed))) << passed << " passed";
      EXPECT_EQ(outside, 0) << "of " << passed << " passing lines";
    }
  }
}

// The bounds find a direction's angle bin from its cosine (against the bins' edge cosines,
// without acos): the same bin as floor(alpha / (pi/2) * kAngleBins) for angles drawn
// uniformly and for angles just either side of every edge (1e-9 rad; the bins are 8e-3
// wide, the cosines' rounding 1e-16 / sin alpha), kAngleBins from pi/2 on.
TEST(LightTracing, EntrancePupilAngleBinsFromCosinesAreTheAnglesBins) {
  const LensSystem lens(parse_lens_text("50 1 1.5 10\n-50 0.1 1 10\n0 0 0 3\n", "singlet.dat"), 50.0);
  const EntrancePupilBounds bounds(lens, 1.5, 10.0);
  constexpr int kBins = EntrancePupilBounds::kAngleBins;
  constexpr double kWidth = 0.5 * std::numbers::pi / kBins;
  Pcg32 rng(43);
  for (int i = 0; i < 20000; ++i) {
    const double alpha = 0.5 * std::numbers::pi * rng.next_double();
    const double nearest_edge = std::round(alpha / kWidth) * kWidth;
    if (std::abs(alpha - nearest_edge) < 1e-12) continue;  // (rounding decides)
    ASSERT_EQ(bounds.angle_bin(std::cos(alpha)), int(std::floor(alpha / kWidth))) << "alpha " << alpha;
  }
  for (int k = 1; k < kBins; ++k) {
    EXPECT_EQ(bounds.angle_bin(std::cos(k * kWidth - 1e-9)), k - 1) << "edge " << k;
    EXPECT_EQ(bounds.angle_bin(std::cos(k * kWidth + 1e-9)), k) << "edge " << k;
  }
  EXPECT_EQ(bounds.angle_bin(1.0), 0);
  EXPECT_EQ(bounds.angle_bin(std::cos(1e-9)), 0);
  EXPECT_EQ(bounds.angle_bin(std::cos(0.5 * std::numbers::pi - 1e-9)), kBins - 1);
  EXPECT_EQ(bounds.angle_bin(0.0), kBins);
  EXPECT_EQ(bounds.angle_bin(-0.5), kBins);
}

// The area of two disks' intersection (the joins' density over a disk pair): the lens of two
// equal disks, 2 r^2 acos(d / 2r) - (d / 2) sqrt(4 r^2 - d^2); unequal ones against a count
// over a 1,000 x 1,000 grid of the smaller disk's square (within 0.2%); disjoint, and one
// inside the other.
TEST(LightTracing, DiskIntersectionAreaIsTheLensArea) {
  for (const double d : {0.1, 1.0, 1.9}) {
    const double expected = 2 * std::acos(d / 2) - d / 2 * std::sqrt(4 - d * d);
    EXPECT_NEAR(disk_intersection_area_mm2({{0.3, -0.2}, 1.0}, {{0.3 + d * 0.6, -0.2 + d * 0.8}, 1.0}), expected,
                1e-12);
  }
  const FrontPlaneDisk small{{0.5, 0.25}, 1.0}, large{{2.0, -0.5}, 2.0};
  constexpr int kGrid = 1000;
  int inside = 0;
  for (int i = 0; i < kGrid; ++i)
    for (int j = 0; j < kGrid; ++j) {
      const Vec2d q{small.centre_mm.x - 1 + (i + 0.5) * 2.0 / kGrid, small.centre_mm.y - 1 + (j + 0.5) * 2.0 / kGrid};
      inside += small.contains(q) && large.contains(q);
    }
  const double counted = inside * 4.0 / (double(kGrid) * kGrid);
  EXPECT_NEAR(disk_intersection_area_mm2(small, large) / counted, 1.0, 2e-3);
  EXPECT_NEAR(disk_intersection_area_mm2(large, small) / counted, 1.0, 2e-3);
  EXPECT_EQ(disk_intersection_area_mm2({{0, 0}, 1.0}, {{2.5, 0}, 1.0}), 0.0);
  EXPECT_DOUBLE_EQ(disk_intersection_area_mm2({{0, 0}, 1.0}, {{0.5, 0.5}, 3.0}), std::numbers::pi);
}

}  // namespace
}  // namespace lr
