// Bidirectional path tracing (issue 21): every strategy weighted by multiple importance
// sampling, the weighted sum converges to the path tracer's image through the three cameras,
// with area, point and spot lights, mirrors, smooth glass and the environment, and through
// a dispersive lens behind a bladed iris. The analytic caustic tests and the thread test
// are in light_tracing_test.cpp (they run both integrators that join light paths).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "camera/camera.h"
#include "camera/camera_importance.h"
#include "core/rng.h"
#include "light_scenes.h"

namespace lr {
namespace {

using namespace light_test;

TEST(Bdpt, ConvergesToThePathTracersImageThroughAPinhole) {
  expect_same_image(Integrator::Bdpt, make_pinhole(kFrom, kAt, 0.45, kSize, kSize), 8, 4);
}

TEST(Bdpt, ConvergesToThePathTracersImageThroughAThinLens) { expect_same_image(Integrator::Bdpt, thin_lens_camera(), 8, 4); }

TEST(Bdpt, ConvergesToThePathTracersImageThroughTheDoubleGauss) {
  expect_same_image(Integrator::Bdpt, realistic_camera(), 8, 8);
}

// The camera's default sampling: rear-plane points from the exit-pupil tables, whose density
// the weights must read back (rear_point_pdf).
TEST(Bdpt, ConvergesThroughTheDoubleGaussSampledByItsExitPupil) {
  auto lens = std::make_shared<LensSystem>(load_lens_file("lenses/dgauss.dat"), 36.36);
  lens->set_film_distance_mm(film_distance_for_focus(*lens, 3.5));
  lens->set_stop_diameter_mm(stop_diameter_for_f_number(*lens, 4.0));
  FilmGeometry film;
  film.width_px = film.height_px = kSize;
  film.diagonal_mm = 30;
  RealisticCamera camera = make_realistic_camera(Mat4::look_at(kFrom, kAt, {0, 1, 0}), lens, film, LensSampling::ExitPupil);
  add_entrance_pupil_bounds(camera);
  expect_same_image(Integrator::Bdpt, camera, 8, 8, specular_room());
}

TEST(Bdpt, MirrorGlassAndEnvironmentConvergeThroughAThinLens) {
  expect_same_image(Integrator::Bdpt, thin_lens_camera(), 16, 8, specular_room());
}

TEST(Bdpt, MirrorGlassAndEnvironmentConvergeThroughTheDoubleGauss) {
  expect_same_image(Integrator::Bdpt, realistic_camera(), 16, 8, specular_room());
}

// Light through rough glass (no delta lobe: every strategy can join it) and absorbing
// glass (a medium between the vertices of a join).
TEST(Bdpt, RoughAndAbsorbingGlassConvergeThroughAPinhole) {
  Scene s = lit_room();
  Material rough = test::glass(0.3f);
  add_sphere(s, {0.2f, 0.35f, 0.9f}, 0.35f, add_material(s, rough), 12, 24);
  Material tinted = test::glass(0);
  tinted.attenuation_color = {0.4f, 0.7f, 0.9f};
  tinted.attenuation_distance_m = 0.3f;
  add_sphere(s, {-0.7f, 0.3f, 0.9f}, 0.3f, add_material(s, tinted), 12, 24);
  expect_same_image(Integrator::Bdpt, make_pinhole(kFrom, kAt, 0.45, kSize, kSize), 16, 8, s);
}

TEST(Bdpt, ConvergesThroughADispersivePatentLensBehindASixBladeIris) {
  auto lens = std::make_shared<LensSystem>(load_lens_file("lenses/patents/1953-angenieux-double-gauss-us2701982.dat"), 60.0);
  ASSERT_TRUE(lens->is_dispersive());
  lens->set_film_distance_mm(film_distance_for_focus(*lens, 3.5));
  lens->set_stop_diameter_mm(stop_diameter_for_f_number(*lens, 2.8));
  lens->set_iris({.blades = 6, .rotation_deg = 10, .curvature = 0}, nullptr);
  FilmGeometry film;
  film.width_px = film.height_px = kSize;
  film.diagonal_mm = 50;
  RealisticCamera camera = make_realistic_camera(Mat4::look_at(kFrom, kAt, {0, 1, 0}), lens, film, LensSampling::RearElement);
  add_entrance_pupil_bounds(camera);
  ASSERT_TRUE(camera.spectral);
  expect_same_image(Integrator::Bdpt, camera, 16, 8, specular_room());
}

// The camera's density of its own rays, as the weights read it: for the pinhole, integrated
// over the solid angle the film sees it is 1 (the film is drawn uniformly). Monte Carlo over
// directions uniform in the cone around the axis that holds the field (its corners at
// cos θ_max); 200,000 directions, about 75% in the field: a standard error near 0.3%.
TEST(Bdpt, PinholeDirectionDensityIntegratesToOneOverTheField) {
  const PinholeCamera pinhole = make_pinhole({0, 0, 0}, {0, 0, -1}, 0.45, 48, 32);
  const Camera camera = pinhole;
  const CameraImportance importance(camera);
  const double tw = pinhole.tan_half_width, th = pinhole.tan_half_height;
  const double cos_max = 1.0 / std::sqrt(1.0 + tw * tw + th * th);
  const double cone_sr = 2.0 * std::numbers::pi * (1.0 - cos_max);
  Pcg32 rng(11);
  constexpr int kN = 200000;
  double sum = 0;
  for (int i = 0; i < kN; ++i) {
    const double cos_t = 1.0 - rng.next_double() * (1.0 - cos_max), phi = 2.0 * std::numbers::pi * rng.next_double();
    const double sin_t = std::sqrt(1.0 - cos_t * cos_t);
    const Vec3d d{sin_t * std::cos(phi), sin_t * std::sin(phi), -cos_t};
    if (std::abs(d.x / cos_t) > tw || std::abs(d.y / cos_t) > th) continue;
    sum += importance.pdf_direction({0, 0, 0}, vec_cast<float>(d * 3.0), kWavelengthD_nm) * cone_sr;
  }
  EXPECT_NEAR(sum / kN, 1.0, 0.012);
}

}  // namespace
}  // namespace lr
