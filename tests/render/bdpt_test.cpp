// Bidirectional path tracing (issue 21): every strategy weighted by multiple importance
// sampling, the weighted sum converges to the path tracer's image through the three cameras,
// with area, point and spot lights, mirrors, smooth glass and the environment, and through
// a dispersive lens behind a bladed iris. The analytic caustic tests and the thread test
// are in light_tracing_test.cpp (they run both integrators that join light paths).
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <numbers>
#include <vector>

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

TEST(Bdpt, ConvergesToThePathTracersImageThroughAThinLens) {
  expect_same_image(Integrator::Bdpt, thin_lens_camera(), 8, 4);
}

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
  RealisticCamera camera =
      make_realistic_camera(Mat4::look_at(kFrom, kAt, {0, 1, 0}), lens, film, LensSampling::ExitPupil);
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
  // The path tracer finds the lamp in the chrome sphere only by hitting it: 32 spp keep its
  // own noise there within the image-mean tolerance.
  expect_same_image(Integrator::Bdpt, camera, 32, 8, specular_room());
}

// A fisheye: the room, its corners and the environment beyond them in one frame, rays
// far off the axis through the strongly curved front element.
TEST(Bdpt, MirrorGlassAndEnvironmentConvergeThroughAFisheye) {
  expect_same_image(Integrator::Bdpt, fisheye_camera(), 16, 8, specular_room());
}

// A white furnace: a Lambertian sphere of albedo a under a constant environment L reflects
// a L everywhere (nothing else to see, no occlusion: every path of any length ends in the
// environment after one bounce or more, and the sphere is convex, so one bounce). The
// environment is the only light: escapes (s = 0), environment samples (s = 1) and light
// paths from the disk beyond the scene joined to the camera (t = 1) share it.
TEST(Bdpt, ASphereInAWhiteFurnaceReflectsItsAlbedo) { expect_white_furnace(Integrator::Bdpt); }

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

// The camera's density of its own ray, which the weights read from the ray itself
// (CameraRay::pdf_per_etendue: p_film p_rear d^2 / cos^4 θ from generate_rays_batch's own
// draw), against the same density found by retracing the ray from the scene side and
// reading the rear-plane density where it crosses (CameraImportance::pdf_direction): equal
// but for rounding, over random rays across the film and the pupil, for rear-element and
// exit-pupil sampling at f/4.
void expect_ray_density_matches_retrace(LensSampling sampling) {
  auto lens = std::make_shared<LensSystem>(load_lens_file("lenses/dgauss.dat"), 36.36);
  lens->set_film_distance_mm(film_distance_for_focus(*lens, 3.5));
  lens->set_stop_diameter_mm(stop_diameter_for_f_number(*lens, 4.0));
  FilmGeometry film;
  film.width_px = 48, film.height_px = 32;
  RealisticCamera realistic = make_realistic_camera(Mat4::look_at(kFrom, kAt, {0, 1, 0}), lens, film, sampling);
  const Camera camera = realistic;
  const CameraImportance importance(camera);
  Pcg32 rng(17);
  std::vector<CameraSample> samples(4096);
  for (CameraSample& s : samples)
    s = {{rng.next_double() * film.width_px, rng.next_double() * film.height_px},
         {rng.next_double(), rng.next_double()}};
  std::vector<std::optional<CameraRay>> rays(samples.size());
  generate_rays_batch(camera, samples, rays);
  int compared = 0, retrace_lost = 0;
  double worst = 0;
  for (size_t i = 0; i < samples.size(); ++i) {
    if (!rays[i]) continue;
    const CameraRay& ray = *rays[i];
    // The scalar camera carries the same density as the batch.
    const std::optional<CameraRay> scalar = generate_ray(camera, samples[i]);
    ASSERT_TRUE(scalar.has_value());
    EXPECT_NEAR(scalar->pdf_per_etendue / ray.pdf_per_etendue, 1.0, 1e-9);
    const Vec3f camera_point = importance.camera_point(ray);
    const Vec3f scene_point = ray.origin + ray.direction * float(0.5 + 4.5 * rng.next_double());
    const double retraced = importance.pdf_direction(camera_point, scene_point, kWavelengthD_nm);
    const double carried =
        importance.pdf_direction_of_sample(samples[i], ray, camera_point, scene_point, kWavelengthD_nm);
    if (!std::isfinite(retraced)) {
      ++retrace_lost;  // the retrace died by rounding, or the point lies outside the join's bounds
      continue;
    }
    ASSERT_TRUE(std::isfinite(carried) && carried > 0);
    worst = std::max(worst, std::abs(carried / retraced - 1.0));
    ++compared;
  }
  EXPECT_GE(compared, 500);
  EXPECT_LE(retrace_lost, compared / 1000);
  // The retrace starts from the points' float coordinates (world, metres: about 1e-7
  // relative), which move its film and rear-plane points; the carried density has no such
  // error.
  EXPECT_LT(worst, 2e-5);
}

TEST(Bdpt, TheCameraRayCarriesTheDensityThatItsRetraceFinds) {
  expect_ray_density_matches_retrace(LensSampling::RearElement);
}

TEST(Bdpt, TheCameraRayCarriesTheDensityThatItsRetraceFindsWithExitPupilSampling) {
  expect_ray_density_matches_retrace(LensSampling::ExitPupil);
}

// The t = 1 joins of many points go through the lens together (connect_batch); each must be
// the join that connect makes of its point alone: the same pass or fail, raster position,
// weight and density, to the batch tracer's rounding. Points spread over the field, near and
// far, more than one batch of them: the double Gauss at f/4, and a spectral patent lens
// behind a 6-blade iris (each ray at its own wavelength).
void expect_batched_joins_equal_single_joins(const RealisticCamera& realistic, bool spectral) {
  const Camera camera = realistic;
  const CameraImportance importance(camera);
  Pcg32 rng(23);
  std::vector<CameraImportance::JoinRequest> requests(300);
  const Mat4& world_from_camera = realistic.world_from_camera;
  for (CameraImportance::JoinRequest& r : requests) {
    const double depth = 0.5 + 6.0 * rng.next_double();
    const Vec3d p_camera{(rng.next_double() - 0.5) * 0.6 * depth, (rng.next_double() - 0.5) * 0.4 * depth, -depth};
    r.point = vec_cast<float>(world_from_camera.apply_point(p_camera));
    r.u = {rng.next_double(), rng.next_double()};
    r.wavelength_nm = spectral ? 380.0 + 400.0 * rng.next_double() : kWavelengthD_nm;
  }
  std::vector<std::optional<CameraConnection>> batched(requests.size());
  importance.connect_batch(requests, batched);
  int passed = 0;
  for (size_t i = 0; i < requests.size(); ++i) {
    const std::optional<CameraConnection> single =
        importance.connect(requests[i].point, requests[i].u, requests[i].wavelength_nm);
    ASSERT_EQ(single.has_value(), batched[i].has_value()) << "join " << i;
    if (!single) continue;
    ++passed;
    EXPECT_NEAR(batched[i]->raster.x, single->raster.x, 1e-6);
    EXPECT_NEAR(batched[i]->raster.y, single->raster.y, 1e-6);
    EXPECT_NEAR(batched[i]->weight / single->weight, 1.0, 1e-9);
    EXPECT_NEAR(batched[i]->pdf_direction / single->pdf_direction, 1.0, 1e-9);
    EXPECT_EQ(batched[i]->camera_point, single->camera_point);
    EXPECT_EQ(batched[i]->distance, single->distance);
  }
  EXPECT_GE(passed, 30);
}

TEST(Bdpt, BatchedJoinsToTheCameraEqualJoinsOneByOne) {
  auto lens = std::make_shared<LensSystem>(load_lens_file("lenses/dgauss.dat"), 36.36);
  lens->set_film_distance_mm(film_distance_for_focus(*lens, 3.5));
  lens->set_stop_diameter_mm(stop_diameter_for_f_number(*lens, 4.0));
  FilmGeometry film;
  film.width_px = 48, film.height_px = 32;
  expect_batched_joins_equal_single_joins(
      make_realistic_camera(Mat4::look_at(kFrom, kAt, {0, 1, 0}), lens, film, LensSampling::ExitPupil), false);
}

TEST(Bdpt, BatchedJoinsToTheCameraEqualJoinsOneByOneThroughADispersiveLensAndIris) {
  auto lens =
      std::make_shared<LensSystem>(load_lens_file("lenses/patents/1953-angenieux-double-gauss-us2701982.dat"), 60.0);
  lens->set_film_distance_mm(film_distance_for_focus(*lens, 3.5));
  lens->set_stop_diameter_mm(stop_diameter_for_f_number(*lens, 2.8));
  lens->set_iris({.blades = 6, .rotation_deg = 10, .curvature = 0}, nullptr);
  FilmGeometry film;
  film.width_px = 48, film.height_px = 32;
  film.diagonal_mm = 50;
  const RealisticCamera camera = make_realistic_camera(Mat4::look_at(kFrom, kAt, {0, 1, 0}), lens, film);
  ASSERT_TRUE(camera.spectral);
  expect_batched_joins_equal_single_joins(camera, true);
}

// The weights' camera density rests on the lens conserving etendue: in the coordinates of a
// ray crossing a plane, (x, y) and the direction's transverse components (u, v), the measure
// dx dy du dv = dA cos θ dω is the same at the film and in front of the lens (n = 1 on both
// sides; the Lagrange invariant of Hamiltonian optics). Checked without the code under
// test: the 4 x 4 Jacobian of film ray -> front-plane ray, by central differences of the
// double Gauss's film -> scene trace, has determinant 1 for rays across the field and the
// stop.
// With lens reflections the same holds along each ghost path (reflect at i, then at j), which
// the weights' densities of ghost rays rest on.
void expect_etendue_conserved(std::optional<std::array<int, 2>> ghost) {
  LensSystem lens(load_lens_file("lenses/dgauss.dat"), 36.36);
  lens.set_film_distance_mm(film_distance_for_focus(lens, 3.0));
  if (ghost) lens.set_reflections({.max_reflections = 2, .sensor_reflectance = 0, .default_coating = {}});
  const double front_plane_mm = lens.surfaces().front().vertex_z_mm + 2.0;
  // (x, y, u, v) at the film -> the same at the front plane; false when the ray dies.
  auto front_ray = [&](const std::array<double, 4>& f, std::array<double, 4>* out) {
    const double w = std::sqrt(1.0 - f[2] * f[2] - f[3] * f[3]);
    LensRay leaving;
    const LensRay in{{f[0], f[1], 0.0}, {f[2], f[3], w}};
    if (!(ghost ? lens.trace_from_film_along(in, *ghost, &leaving).passed()
                : lens.trace_from_film(in, &leaving).passed()))
      return false;
    const double t = (front_plane_mm - leaving.origin.z) / leaving.direction.z;
    *out = {leaving.origin.x + t * leaving.direction.x, leaving.origin.y + t * leaving.direction.y, leaving.direction.x,
            leaving.direction.y};
    return true;
  };
  Pcg32 rng(5);
  int checked = 0;
  for (int trial = 0; trial < 4000 && checked < 60; ++trial) {
    const std::array<double, 4> f{(rng.next_double() - 0.5) * 24, (rng.next_double() - 0.5) * 16,
                                  (rng.next_double() - 0.5) * 0.7, (rng.next_double() - 0.5) * 0.7};
    std::array<double, 4> centre{};
    if (!front_ray(f, &centre)) continue;
    double j[4][4];
    bool all_pass = true;
    for (int k = 0; k < 4 && all_pass; ++k) {
      const double h = k < 2 ? 1e-4 : 1e-6;  // mm, and direction components
      std::array<double, 4> plus = f, minus = f, a{}, b{};
      plus[size_t(k)] += h;
      minus[size_t(k)] -= h;
      all_pass = front_ray(plus, &a) && front_ray(minus, &b);
      for (int i = 0; i < 4; ++i) j[i][k] = (a[size_t(i)] - b[size_t(i)]) / (2 * h);
    }
    if (!all_pass) continue;
    // Determinant by Gaussian elimination with partial pivoting.
    double det = 1;
    for (int c = 0; c < 4; ++c) {
      int pivot = c;
      for (int r = c + 1; r < 4; ++r)
        if (std::abs(j[r][c]) > std::abs(j[pivot][c])) pivot = r;
      if (pivot != c) {
        for (int k = 0; k < 4; ++k) std::swap(j[c][k], j[pivot][k]);
        det = -det;
      }
      det *= j[c][c];
      for (int r = c + 1; r < 4; ++r) {
        const double m = j[r][c] / j[c][c];
        for (int k = c; k < 4; ++k) j[r][k] -= m * j[c][k];
      }
    }
    EXPECT_NEAR(det, 1.0, 1e-3) << "film ray (" << f[0] << ", " << f[1] << ", " << f[2] << ", " << f[3] << ")";
    ++checked;
  }
  EXPECT_GE(checked, 30);
}

TEST(Bdpt, TheLensConservesEtendueBetweenFilmAndFrontPlane) { expect_etendue_conserved(std::nullopt); }

TEST(Bdpt, TheLensConservesEtendueAlongItsGhostPaths) {
  // Film -> scene order: the first reflection turns the ray back toward the film, so j > i.
  for (const std::array<int, 2> ghost : {std::array{3, 8}, std::array{0, 4}, std::array{6, 10}}) {
    SCOPED_TRACE(::testing::Message() << "ghost " << ghost[0] << ", " << ghost[1]);
    expect_etendue_conserved(ghost);
  }
}

}  // namespace
}  // namespace lr
