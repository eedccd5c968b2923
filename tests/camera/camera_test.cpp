// Cameras: film geometry, orientation of the image, the irradiance weight of the realistic
// camera (Kolb et al. 1995 eq. 4) and the matching of the pinhole and thin-lens models.
// Reference values are computed here by independent means (closed forms, Monte Carlo over
// directions traced straight through the lens), never taken from the code under test.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include "camera/camera.h"
#include "camera/camera_factory.h"
#include "core/rng.h"
#include "core/sampling.h"
#include "lens_files/lens_file.h"
#include "optics/lens_analysis.h"
#include "optics/lens_system.h"
#include "support/lens_estimates.h"

namespace lr {
namespace {

constexpr double pi = std::numbers::pi;

// A lens focused at focus_m metres from the film plane.
std::shared_ptr<const LensSystem> load_lens_path(const std::string& path, double focus_m = 10.0,
                                                 std::optional<double> stop_mm = std::nullopt) {
  auto lens = std::make_shared<LensSystem>(load_lens_file(path), 50.0, stop_mm);
  lens->set_film_distance_mm(film_distance_for_focus(*lens, focus_m));
  return lens;
}
std::shared_ptr<const LensSystem> load_lens(const std::string& name, double focus_m = 10.0,
                                            std::optional<double> stop_mm = std::nullopt) {
  return load_lens_path("lenses/" + name, focus_m, stop_mm);
}

// The shipped lenses (top level of lenses/).
std::vector<std::string> shipped_lens_paths() {
  std::vector<std::string> paths;
  for (const auto& e : std::filesystem::directory_iterator("lenses"))
    if (e.is_regular_file() && e.path().extension() == ".dat") paths.push_back(e.path().string());
  std::sort(paths.begin(), paths.end());
  return paths;
}

FilmGeometry full_frame(int w = 300, int h = 200) { return FilmGeometry{w, h, 43.27}; }

Vec3d to_d(Vec3f v) { return vec_cast<double>(v); }

TEST(FilmGeometry, WidthAndHeightFollowDiagonalAndAspect) {
  // 3:2 image: width = diag * 3 / sqrt(13), height = diag * 2 / sqrt(13).
  const FilmGeometry film{600, 400, 43.27};
  EXPECT_NEAR(film.width_mm(), 43.27 * 3 / std::sqrt(13.0), 1e-12);
  EXPECT_NEAR(film.height_mm(), 43.27 * 2 / std::sqrt(13.0), 1e-12);
  const FilmGeometry square{100, 100, 10.0};
  EXPECT_NEAR(square.width_mm(), 10.0 / std::sqrt(2.0), 1e-12);
}

TEST(RealisticCamera, FilmPointIsInvertedRaster) {
  const RealisticCamera camera = make_realistic_camera(Mat4::identity(), load_lens("dgauss.dat"), full_frame());
  const Vec2d corner = film_point_mm(camera, {0, 0});  // top-left raster corner
  EXPECT_NEAR(corner.x, 0.5 * camera.film.width_mm(), 1e-12);
  EXPECT_NEAR(corner.y, -0.5 * camera.film.height_mm(), 1e-12);
  const Vec2d centre = film_point_mm(camera, {150, 100});
  EXPECT_NEAR(centre.x, 0, 1e-12);
  EXPECT_NEAR(centre.y, 0, 1e-12);
}

TEST(RealisticCamera, ImageIsUprightAndUnmirrored) {
  const auto paths = shipped_lens_paths();
  ASSERT_GE(paths.size(), 4u);
  for (const std::string& path : paths) {
    SCOPED_TRACE(path);
    const RealisticCamera camera = make_realistic_camera(Mat4::identity(), load_lens_path(path), full_frame());
    // A raster point in the top-left quadrant (near enough to the centre that every lens,
    // the fisheye included, passes light there) must look up and to the left.
    Pcg32 rng(7);
    int passed = 0;
    for (int i = 0; i < 4000 && passed < 50; ++i) {
      const auto ray = generate_ray(camera, {{120, 80}, {rng.next_double(), rng.next_double()}});
      if (!ray) continue;
      ++passed;
      EXPECT_LT(ray->direction.x, 0);
      EXPECT_GT(ray->direction.y, 0);
      EXPECT_LT(ray->direction.z, 0);
    }
    EXPECT_GT(passed, 10);
  }
}

TEST(RealisticCamera, CentreRayIsOnAxis) {
  const RealisticCamera camera = make_realistic_camera(Mat4::identity(), load_lens("dgauss.dat"), full_frame());
  // Lens sample (1/2, 1/2) is the centre of the rear disk.
  const auto ray = generate_ray(camera, {{150, 100}, {0.5, 0.5}});
  ASSERT_TRUE(ray.has_value());
  EXPECT_NEAR(ray->origin.x, 0, 1e-7);
  EXPECT_NEAR(ray->origin.y, 0, 1e-7);
  EXPECT_LT(ray->origin.z, -0.036);  // in front of the film, at the front element
  EXPECT_NEAR(ray->direction.z, -1, 1e-7);
  // On axis cos(theta) = 1: weight = A / d^2, A = the rear disk the camera samples, which
  // on axis is the rim's shadow on the vertex plane: a d / z_rim for semi-aperture a.
  const auto& rear = camera.lens->surfaces().back();
  const double d = camera.lens->rear_z_mm(), R = rear.radius_mm, a = rear.aperture_radius_mm;
  const double z_rim = d - R + std::copysign(std::sqrt(R * R - a * a), R);
  const double r = a * d / z_rim;
  EXPECT_NEAR(ray->weight, pi * r * r / (d * d), 1e-5);
}

TEST(RealisticCamera, WorldTransformIsApplied) {
  const Mat4 world_from_film = Mat4::look_at({1, 2, 3}, {1, 2, -7}, {0, 1, 0}) * Mat4::identity();
  const Mat4 rotated = Mat4::look_at({1, 2, 3}, {11, 2, 3}, {0, 1, 0});  // looks down +X
  const auto lens = load_lens("dgauss.dat");
  const RealisticCamera a = make_realistic_camera(world_from_film, lens, full_frame());
  const RealisticCamera b = make_realistic_camera(rotated, lens, full_frame());
  const auto ra = generate_ray(a, {{150, 100}, {0.5, 0.5}});
  const auto rb = generate_ray(b, {{150, 100}, {0.5, 0.5}});
  ASSERT_TRUE(ra && rb);
  EXPECT_NEAR(ra->direction.z, -1, 1e-6);
  EXPECT_NEAR(rb->direction.x, 1, 1e-6);
  // Both start at the front element, the same distance in front of the film centre (1, 2, 3).
  EXPECT_NEAR(3 - ra->origin.z, rb->origin.x - 1, 1e-6);
  EXPECT_NEAR(rb->origin.y, 2, 1e-6);
}

TEST(RealisticCamera, WeightIntegratesToProjectedSolidAngleOfExitPupil) {
  // Two-sided z-test at 4 sigma (false alarm about 6e-5), fixed seeds.
  struct Case {
    std::string lens;
    std::optional<double> stop_mm;
  };
  std::vector<Case> cases;
  for (const std::string& path : shipped_lens_paths()) cases.push_back({path, {}});
  cases.push_back({"lenses/dgauss.dat", 6.0});
  for (const Case& c : cases) {
    const RealisticCamera camera = make_realistic_camera(Mat4::identity(), load_lens_path(c.lens, 10.0, c.stop_mm), full_frame());
    for (const double frac : {0.0, 0.5, 0.9}) {
      SCOPED_TRACE(c.lens + " field " + std::to_string(frac));
      const Vec2d x{frac * 0.5 * camera.film.diagonal_mm * 0.8, frac * 0.5 * camera.film.diagonal_mm * 0.6};
      const test::Estimate ref = test::projected_solid_angle_by_directions(*camera.lens, x, 200000, 12345);
      const test::Estimate est = test::mean_camera_weight(camera, x, 100000, 999);
      EXPECT_LT(std::abs(est.mean - ref.mean), 4 * std::hypot(ref.std_error, est.std_error) + 1e-12)
          << "ref " << ref.mean << " est " << est.mean;
      if (frac == 0.0) {
        EXPECT_GT(ref.mean, 0.0);
      }
    }
  }
}

// Where the pinhole looks at a raster corner, the realistic camera must image the scene
// there too: a point on the plane of focus along the pinhole ray is imaged by the real lens
// (bundle centroid on the film) at that raster corner's film point.
Vec2d image_centroid_on_film(const LensSystem& lens, Vec3d scene_point_mm, int n) {
  Pcg32 rng(3);
  const double front_r = lens.surfaces().front().aperture_radius_mm;
  Vec2d sum{0, 0};
  int count = 0;
  for (int i = 0; i < n; ++i) {
    const Vec2d p = concentric_sample_disk({rng.next_double(), rng.next_double()}) * front_r;
    const Vec3d target{p.x, p.y, lens.front_z_mm()};
    LensRay out;
    if (!lens.trace_from_scene({scene_point_mm, normalize(target - scene_point_mm)}, &out).passed()) continue;
    const double t = -out.origin.z / out.direction.z;
    sum = sum + Vec2d{out.origin.x + t * out.direction.x, out.origin.y + t * out.direction.y};
    ++count;
  }
  EXPECT_GT(count, n / 100);
  return sum * (1.0 / std::max(count, 1));
}

TEST(MatchedCameras, PinholeAndThinLensSeeTheRealisticFieldOfView) {
  const RealisticCamera real = make_realistic_camera(Mat4::identity(), load_lens("dgauss.dat"), full_frame());
  const PinholeCamera pinhole = make_pinhole_matching(real);
  const ThinLensCamera thin = make_thin_lens_matching(real);
  for (const Vec2d raster : {Vec2d{0, 0}, Vec2d{300, 100}, Vec2d{150, 200}, Vec2d{60, 170}}) {
    SCOPED_TRACE(::testing::Message() << "raster " << raster.x << "," << raster.y);
    const auto pr = generate_ray(pinhole, {raster, {0.5, 0.5}});
    const auto tr = generate_ray(thin, {raster, {0.5, 0.5}});  // the lens centre: the thin lens's chief ray
    ASSERT_TRUE(pr && tr);
    EXPECT_NEAR(dot(to_d(pr->direction), to_d(tr->direction)), 1.0, 1e-6);  // float rays
    EXPECT_NEAR(length(to_d(pr->origin) - to_d(tr->origin)), 0.0, 1e-7);
    // Camera space (m, -Z forward) -> lens frame (mm, +z forward); 10 m from the film plane.
    const Vec3d o{pr->origin.x * 1e3, pr->origin.y * 1e3, -pr->origin.z * 1e3};
    const Vec3d d{pr->direction.x, pr->direction.y, -double(pr->direction.z)};
    const Vec3d scene_point = o + d * ((10000.0 - o.z) / d.z);
    const Vec2d img = image_centroid_on_film(*real.lens, scene_point, 20000);
    const Vec2d want = film_point_mm(real, raster);
    // 1% of the half-diagonal: distortion and coma of the double Gauss at f/2 are below that.
    EXPECT_NEAR(img.x, want.x, 0.01 * 0.5 * real.film.diagonal_mm);
    EXPECT_NEAR(img.y, want.y, 0.01 * 0.5 * real.film.diagonal_mm);
  }
  // The pinhole sits in front of the film, inside the lens (the entrance pupil of the double Gauss).
  EXPECT_LT(pinhole.world_from_camera.m[2][3], -real.lens->rear_z_mm() * 1e-3);
  EXPECT_GT(pinhole.world_from_camera.m[2][3], -real.lens->front_z_mm() * 1e-3);
}

TEST(MatchedCameras, ThinLensRaysFromOneFilmPointMeetOnThePlaneOfFocus) {
  const RealisticCamera real = make_realistic_camera(Mat4::identity(), load_lens("dgauss.dat"), full_frame());
  const ThinLensCamera thin = make_thin_lens_matching(real);
  ASSERT_TRUE(std::isfinite(thin.focus_distance_m));
  EXPECT_GT(thin.aperture_radius_m, 0.005);  // f/2 with f = 50 mm: about 12 mm radius
  const double lens_z = thin.world_from_camera.m[2][3];
  const double plane_z = lens_z - thin.focus_distance_m;
  Pcg32 rng(11);
  for (const Vec2d raster : {Vec2d{150, 100}, Vec2d{20, 30}}) {
    std::optional<Vec3d> first;
    double max_spread = 0, max_origin_spread = 0;
    for (int i = 0; i < 64; ++i) {
      const auto r = generate_ray(thin, {raster, {rng.next_double(), rng.next_double()}});
      ASSERT_TRUE(r.has_value());
      const Vec3d o = to_d(r->origin), d = to_d(r->direction);
      const Vec3d hit = o + d * ((plane_z - o.z) / d.z);
      if (!first) first = hit;
      max_spread = std::max(max_spread, length(hit - *first));
      max_origin_spread = std::max(max_origin_spread, length(o - Vec3d{0, 0, lens_z}));
    }
    EXPECT_LT(max_spread, 1e-4);            // 0.1 mm at about 10 m (float rays)
    EXPECT_GT(max_origin_spread, 0.002);    // the rays really start across the aperture
  }
  // The real lens focuses the same plane: an axial point there images at the film centre.
  const Vec2d img = image_centroid_on_film(*real.lens, {0, 0, -plane_z * 1e3}, 5000);
  EXPECT_NEAR(img.x, 0, 1e-3);
  EXPECT_NEAR(img.y, 0, 1e-3);
}

TEST(CameraBatch, SameRaysAndWeightsAsOneByOne) {
  // generate_rays_batch against generate_ray for every camera model and both lens sampling
  // modes, on lenses with few and many rays lost (the double Gauss, the wide angle at the
  // film corners): the same samples must give the same fates and, to rounding (the batch
  // tracer may contract multiply-adds; the rays are float), the same rays and weights. 1000
  // samples: 15 full batches and a partial one.
  const Mat4 pose = Mat4::look_at({1, 2, 3}, {0, 0.5, -2}, {0, 1, 0});
  for (const char* name : {"dgauss.dat", "wide.22mm.dat"}) {
    const auto lens = load_lens(name);
    const FilmGeometry film = full_frame();
    const RealisticCamera rear = make_realistic_camera(pose, lens, film, LensSampling::RearElement);
    const RealisticCamera pupil = make_realistic_camera(pose, lens, film, LensSampling::ExitPupil);
    const std::vector<std::pair<std::string, Camera>> cameras = {
        {"rear", rear}, {"pupil", pupil}, {"pinhole", make_pinhole_matching(rear)}, {"thin lens", make_thin_lens_matching(rear)}};
    for (const auto& [model, camera] : cameras) {
      SCOPED_TRACE(std::string(name) + " " + model);
      Pcg32 rng(5);
      std::vector<CameraSample> samples(1000);
      for (CameraSample& s : samples)
        s = {{film.width_px * rng.next_double(), film.height_px * rng.next_double()}, {rng.next_double(), rng.next_double()}};
      std::vector<std::optional<CameraRay>> batch(samples.size());
      generate_rays_batch(camera, samples, batch);
      int passed = 0, fate_mismatches = 0;
      for (size_t i = 0; i < samples.size(); ++i) {
        const auto one = generate_ray(camera, samples[i]);
        if (one.has_value() != batch[i].has_value()) {
          ++fate_mismatches;
          continue;
        }
        if (!one) continue;
        ++passed;
        EXPECT_LT(length(to_d(one->origin) - to_d(batch[i]->origin)), 1e-6) << "sample " << i;  // m
        EXPECT_LT(length(to_d(one->direction) - to_d(batch[i]->direction)), 1e-5) << "sample " << i;
        EXPECT_NEAR(batch[i]->weight, one->weight, 1e-5 * one->weight) << "sample " << i;
      }
      EXPECT_EQ(fate_mismatches, 0);
      EXPECT_GT(passed, 50);  // the wide angle passes about 7% of its rear-disk samples
    }
  }
}

}  // namespace
}  // namespace lr
