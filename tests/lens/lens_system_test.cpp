// Exact tracing through the lens against closed forms: Snell's law at known angles, total
// internal reflection, sphere intersections, the stop rim, reversibility, and focusing.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/rng.h"
#include "core/sampling.h"
#include "lens_files/lens_file.h"
#include "lens_files/table_file.h"
#include "optics/lens_analysis.h"
#include "optics/iris.h"
#include "optics/lens_system.h"

namespace lr {
namespace {

constexpr double kPi = std::numbers::pi;

LensSurfaceSpec surface(double radius, double thickness, double ior, double aperture, bool stop = false) {
  LensSurfaceSpec s;
  s.radius_mm = radius;
  s.thickness_mm = thickness;
  s.ior = ior;
  s.aperture_diameter_mm = aperture;
  s.is_stop = stop;
  return s;
}

// A stop in air, then one surface with glass of index n behind it: the film sits in the
// glass, so a ray from the film meets a single glass -> air interface (built directly,
// since the file reader rightly refuses film-side glass).
LensSystem glass_to_air(double radius, double n, double film_mm = 10) {
  LensPrescription p;
  p.name = "test";
  p.surfaces = {surface(0, 5, 0, 60, true), surface(radius, 0, n, 38)};
  p.stop_index = 0;
  return LensSystem(p, film_mm);
}

// sin of the angle between two directions (|a x b|, exact for small angles too).
double sin_between(Vec3d a, Vec3d b) { return length(cross(normalize(a), normalize(b))); }

TEST(LensSystem, FlatInterfaceObeysSnellAtKnownAngles) {
  // A flat interface: the designated-stop tracer path for radius 0 (normal +z).
  LensPrescription p;
  p.name = "flat";
  p.surfaces = {surface(0, 5, 0, 200, true), surface(0, 0, 1.5, 200)};
  p.stop_index = 0;
  const LensSystem lens(p, 10);
  for (double theta_deg : {0.0, 10.0, 30.0, 41.0}) {
    SCOPED_TRACE(theta_deg);
    const double th = theta_deg * kPi / 180;
    LensRay out;
    ASSERT_TRUE(lens.trace_from_film({{0, 0, 0}, {std::sin(th), 0, std::cos(th)}}, &out).passed());
    // n1 sin(theta1) = n2 sin(theta2), glass 1.5 -> air.
    EXPECT_NEAR(sin_between(out.direction, {0, 0, 1}), 1.5 * std::sin(th), 1e-12);
    EXPECT_NEAR(length(out.direction), 1.0, 1e-14);
    EXPECT_NEAR(out.direction.y, 0.0, 1e-15);
  }
}

TEST(LensSystem, TotalInternalReflectionKillsTheRay) {
  LensPrescription p;
  p.name = "flat";
  p.surfaces = {surface(0, 5, 0, 200, true), surface(0, 0, 1.5, 200)};
  p.stop_index = 0;
  const LensSystem lens(p, 10);
  // Critical angle asin(1/1.5) = 41.81 degrees.
  for (double theta_deg : {41.9, 60.0}) {
    const double th = theta_deg * kPi / 180;
    std::vector<LensHit> path;
    const TraceOutcome r = lens.trace_from_film({{0, 0, 0}, {std::sin(th), 0, std::cos(th)}}, nullptr, &path);
    EXPECT_EQ(r.fate, RayFate::TotalInternalReflection);
    EXPECT_EQ(r.surface, 1);
    ASSERT_EQ(path.size(), 1u);
    EXPECT_EQ(path[0].fate, RayFate::TotalInternalReflection);
  }
}

TEST(LensSystem, SphereIntersectionAndRefractionMatchClosedForm) {
  for (double radius : {20.0, -20.0, 50000.0}) {
    SCOPED_TRACE(radius);
    const LensSystem lens = glass_to_air(radius, 1.5);
    const double zv = lens.surfaces()[1].vertex_z_mm;
    EXPECT_DOUBLE_EQ(zv, 10);
    for (double h : {0.0, 2.0, 5.0, 12.0}) {
      SCOPED_TRACE(h);
      std::vector<LensHit> path;
      LensRay out;
      const TraceOutcome r = lens.trace_from_film({{h, 0, 0}, {0, 0, 1}}, &out, &path);
      // Axis-parallel ray: hits the cap through the vertex at z = z_v - R + sign(R) sqrt(R^2 - h^2).
      const double z_hit = zv - radius + std::copysign(std::sqrt(radius * radius - h * h), radius);
      ASSERT_GE(path.size(), 1u);
      EXPECT_NEAR(path[0].point.z, z_hit, 1e-9);
      EXPECT_DOUBLE_EQ(path[0].point.x, h);
      // Incidence angle = the normal's tilt asin(h/|R|); Snell: sin t = 1.5 sin i.
      const double sin_t = 1.5 * h / std::abs(radius);
      if (sin_t > 1) {
        EXPECT_EQ(r.fate, RayFate::TotalInternalReflection);
        continue;
      }
      ASSERT_TRUE(r.passed());
      const Vec3d centre{0, 0, zv - radius};
      const Vec3d normal = normalize(path[0].point - centre);
      EXPECT_NEAR(sin_between(out.direction, normal), sin_t, 1e-12);
      // Coplanar with the normal and the incident ray (the x-z plane).
      EXPECT_NEAR(out.direction.y, 0, 1e-15);
    }
  }
  // 1.5 * 15/20 > 1: total internal reflection at a sphere.
  EXPECT_EQ(glass_to_air(20, 1.5).trace_from_film({{15, 0, 0}, {0, 0, 1}}, nullptr).fate, RayFate::TotalInternalReflection);
}

TEST(LensSystem, ObliqueSphereHitMatchesQuadratic) {
  const LensSystem lens = glass_to_air(-20, 1.0 + 1e-12);  // index ~1: the ray goes straight on
  const Vec3d o{3, -1, 0};
  const Vec3d d = normalize(Vec3d{0.2, 0.1, 1});
  std::vector<LensHit> path;
  ASSERT_TRUE(lens.trace_from_film({o, d}, nullptr, &path).passed());
  // |o + t d - c|^2 = R^2 with c = (0, 0, z_v + 20), the nearer root (the cap faces the film).
  const Vec3d oc = o - Vec3d{0, 0, 30};
  const double b = dot(oc, d), c = dot(oc, oc) - 400;
  const double t = -b - std::sqrt(b * b - c);
  const Vec3d expected = o + d * t;
  EXPECT_NEAR(path[0].point.x, expected.x, 1e-12);
  EXPECT_NEAR(path[0].point.y, expected.y, 1e-12);
  EXPECT_NEAR(path[0].point.z, expected.z, 1e-12);
}

// A rear stop (the last surface), so rays from the film reach it in a straight line.
LensSystem rear_stop_lens() {
  return LensSystem(parse_lens_text("-30 4 1.5 40\n30 2 1 12\n0 0 0 10\n", "rear.dat"), 20);
}

TEST(LensSystem, StopRimBlocksAndInsidePasses) {
  LensSystem lens = rear_stop_lens();
  auto through_stop = [&](double r) {
    return lens.trace_from_film({{0, 0, 0}, normalize(Vec3d{r, 0, 20})}, nullptr);
  };
  EXPECT_TRUE(through_stop(4.99).passed());
  EXPECT_EQ(through_stop(5.01).fate, RayFate::BlockedByStop);
  EXPECT_EQ(through_stop(5.01).surface, 2);
  lens.set_stop_diameter_mm(6);
  EXPECT_EQ(through_stop(4.99).fate, RayFate::BlockedByStop);
  EXPECT_TRUE(through_stop(2.99).passed());
  // Through the stop but outside the 6 mm semi-aperture of the surface just in front of it.
  lens.set_stop_diameter_mm(10);
  const Vec3d start{-30, 0, 0};
  const TraceOutcome r = lens.trace_from_film({start, normalize(Vec3d{4.9, 0, 20} - start)}, nullptr);
  EXPECT_EQ(r.fate, RayFate::BlockedByRim);
  EXPECT_EQ(r.surface, 1);
}

TEST(LensSystem, RejectsStopLargerThanTheMaximum) {
  LensSystem lens(load_lens_file("lenses/dgauss.dat"), 36.36);
  EXPECT_DOUBLE_EQ(lens.max_stop_diameter_mm(), 17.1);
  try {
    lens.set_stop_diameter_mm(20);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "--aperture: 20 mm is larger than the fully open stop of dgauss, 17.1 mm");
  }
  EXPECT_THROW(LensSystem(load_lens_file("lenses/dgauss.dat"), 36.36, 0.0), InputError);
  EXPECT_NO_THROW(lens.set_stop_diameter_mm(17.1));
}

TEST(LensSystem, FilmToSceneToFilmReturnsToTheStart) {
  const LensSystem lens(load_lens_file("lenses/dgauss.dat"), 36.36);
  Pcg32 rng(7);
  int passed = 0;
  for (int i = 0; i < 2000; ++i) {
    const Vec3d film{(rng.next_double() - 0.5) * 36, (rng.next_double() - 0.5) * 24, 0};
    const Vec2d disk = concentric_sample_disk({rng.next_double(), rng.next_double()});
    const Vec3d rear{disk.x * lens.rear_aperture_radius_mm(), disk.y * lens.rear_aperture_radius_mm(), lens.rear_z_mm()};
    const Vec3d d = normalize(rear - film);
    LensRay out;
    if (!lens.trace_from_film({film, d}, &out).passed()) continue;
    ++passed;
    LensRay back;
    ASSERT_TRUE(lens.trace_from_scene({out.origin + out.direction * 10.0, -out.direction}, &back).passed());
    const double t = -back.origin.z / back.direction.z;
    EXPECT_NEAR(back.origin.x + t * back.direction.x, film.x, 1e-9);
    EXPECT_NEAR(back.origin.y + t * back.direction.y, film.y, 1e-9);
    EXPECT_NEAR(dot(back.direction, -d), 1.0, 1e-12);
  }
  EXPECT_GT(passed, 200);
}

TEST(LensSystem, BatchTraceMatchesScalarTrace) {
  for (const char* file : {"lenses/dgauss.dat", "lenses/fisheye.10mm.dat", "lenses/wide.22mm.dat",
                           "lenses/iset/reversed.telephoto.37deg.100mm.dat"}) {
    SCOPED_TRACE(file);
    const LensSystem lens(load_lens_file(file), infinity_focus_film_distance(LensSystem(load_lens_file(file), 10)));
    Pcg32 rng(3);
    int fates[5] = {};
    for (int round = 0; round < 40; ++round) {
      LensRayBatch batch;
      std::vector<LensRay> rays;
      batch.count = 1 + round % LensRayBatch::kCapacity;  // partial batches too
      for (int i = 0; i < batch.count; ++i) {
        const Vec3d film{(rng.next_double() - 0.5) * 36, (rng.next_double() - 0.5) * 24, 0};
        const Vec2d d = concentric_sample_disk({rng.next_double(), rng.next_double()});
        const double r = 1.2 * lens.rear_aperture_radius_mm();  // some rays miss the rear rim too
        rays.push_back({film, normalize(Vec3d{d.x * r, d.y * r, lens.rear_z_mm()} - film)});
        batch.set(i, rays.back());
      }
      lens.trace_from_film_batch(batch);
      for (int i = 0; i < batch.count; ++i) {
        LensRay out;
        const TraceOutcome o = lens.trace_from_film(rays[i], &out);
        ++fates[int(o.fate)];
        ASSERT_EQ(batch.fate[i], o.fate) << i;
        ASSERT_EQ(batch.surface[i], o.surface) << i;
        if (!o.passed()) continue;
        const LensRay b = batch.ray(i);
        EXPECT_NEAR(b.origin.x, out.origin.x, 1e-9);
        EXPECT_NEAR(b.origin.y, out.origin.y, 1e-9);
        EXPECT_NEAR(b.origin.z, out.origin.z, 1e-9);
        EXPECT_NEAR(dot(b.direction, out.direction), 1.0, 1e-12);
      }
    }
    EXPECT_GT(fates[int(RayFate::Passed)], 0);
    EXPECT_GT(fates[int(RayFate::BlockedByRim)] + fates[int(RayFate::BlockedByStop)], 0);
  }
}

TEST(LensSystem, SceneBatchTraceMatchesScalarTrace) {
  // trace_from_scene_batch against trace_from_scene, ray by ray: spheres (both roots), a
  // conic, an even asphere (the scalar fallback), a 6-blade iris, and a dispersive patent
  // lens traced per ray at its own wavelength (index tables within 1e-8: looser tolerances).
  // Rays from points in front of the lens toward its front cap (widened by 20%), so that
  // rims, the stop and the blades stop some of them.
  struct Case {
    const char* file;
    int blades;
    bool spectral;
    double aim = 1.2;  // of the front cap's radius
  };
  // The fisheye's pupil is small beside its front cap: its rays aim near the axis.
  for (const Case& c : {Case{"lenses/dgauss.dat", 0, false}, Case{"lenses/fisheye.10mm.dat", 0, false, 0.1},
                        Case{"lenses/dgauss.dat", 6, false}, Case{"lenses/zemax/plano_hyperbolic_50mm.zmx", 0, false},
                        Case{"lenses/zemax/even_asphere_50mm.zmx", 0, false},
                        Case{"lenses/patents/1953-angenieux-double-gauss-us2701982.dat", 0, true}}) {
    SCOPED_TRACE(std::string(c.file) + " blades " + std::to_string(c.blades));
    LensSystem lens(load_lens_file(c.file), infinity_focus_film_distance(LensSystem(load_lens_file(c.file), 10)));
    if (c.blades) lens.set_iris(IrisShape{.blades = c.blades, .rotation_deg = 15});
    const double tol_point = c.spectral ? 1e-6 : 1e-9, tol_direction = c.spectral ? 1e-7 : 1e-12;
    Pcg32 rng(9);
    int fates[6] = {};
    for (int round = 0; round < 40; ++round) {
      LensRayBatch batch;
      batch.spectral = c.spectral;
      std::vector<LensRay> rays;
      batch.count = 1 + (17 * round) % LensRayBatch::kCapacity;  // partial batches too
      for (int i = 0; i < batch.count; ++i) {
        const double front_r = c.aim * lens.surfaces()[0].aperture_radius_mm;
        // 300 mm away, up to 80 degrees off the axis (the fisheye's field).
        const double theta = 1.4 * rng.next_double(), phi = 2 * std::numbers::pi * rng.next_double();
        const Vec3d from = Vec3d{0, 0, lens.front_z_mm()} +
                           Vec3d{std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta)} * 300.0;
        const Vec2d d = concentric_sample_disk({rng.next_double(), rng.next_double()});
        rays.push_back({from, normalize(Vec3d{d.x * front_r, d.y * front_r, lens.front_z_mm()} - from)});
        batch.set(i, rays.back());
        batch.wavelength_nm[i] = 380 + 400 * rng.next_double();
      }
      lens.trace_from_scene_batch(batch);
      for (int i = 0; i < batch.count; ++i) {
        LensRay out;
        const TraceOutcome o =
            lens.trace_from_scene(rays[i], &out, nullptr, c.spectral ? batch.wavelength_nm[i] : kWavelengthD_nm);
        ++fates[std::min(5, int(o.fate))];
        ASSERT_EQ(batch.fate[i], o.fate) << i;
        ASSERT_EQ(batch.surface[i], o.surface) << i;
        if (!o.passed()) continue;
        EXPECT_EQ(batch.transmission[i], o.transmission);
        const LensRay b = batch.ray(i);
        EXPECT_NEAR(b.origin.x, out.origin.x, tol_point);
        EXPECT_NEAR(b.origin.y, out.origin.y, tol_point);
        EXPECT_NEAR(b.origin.z, out.origin.z, tol_point);
        EXPECT_NEAR(b.direction.x, out.direction.x, tol_direction);
        EXPECT_NEAR(b.direction.y, out.direction.y, tol_direction);
        EXPECT_NEAR(b.direction.z, out.direction.z, tol_direction);
      }
    }
    EXPECT_GT(fates[int(RayFate::Passed)], 20);
    EXPECT_GT(fates[int(RayFate::BlockedByRim)] + fates[int(RayFate::BlockedByStop)], 20);
  }
}

TEST(LensSystem, SceneBatchTraceReturnsToTheFilmPointItCameFrom) {
  // Independent of the scalar code: a film point traced to the scene (trace_from_film) and
  // the leaving ray reversed through trace_from_scene_batch meet the film plane where the
  // ray started (Snell's law is reversible), and leave the lens along the reversed direction.
  const LensSystem lens(load_lens_file("lenses/dgauss.dat"), 36.36);
  Pcg32 rng(21);
  LensRayBatch batch;
  std::vector<Vec3d> film_points, directions;
  while (batch.count < LensRayBatch::kCapacity) {
    const Vec3d film{(rng.next_double() - 0.5) * 36, (rng.next_double() - 0.5) * 24, 0};
    const Vec2d disk = concentric_sample_disk({rng.next_double(), rng.next_double()});
    const Vec3d rear{disk.x * lens.rear_aperture_radius_mm(), disk.y * lens.rear_aperture_radius_mm(), lens.rear_z_mm()};
    const Vec3d d = normalize(rear - film);
    LensRay out;
    if (!lens.trace_from_film({film, d}, &out).passed()) continue;
    batch.set(batch.count++, {out.origin + out.direction * 10.0, -out.direction});
    film_points.push_back(film), directions.push_back(d);
  }
  lens.trace_from_scene_batch(batch);
  for (int i = 0; i < batch.count; ++i) {
    ASSERT_EQ(batch.fate[i], RayFate::Passed) << i;
    const LensRay back = batch.ray(i);
    const double t = -back.origin.z / back.direction.z;
    EXPECT_NEAR(back.origin.x + t * back.direction.x, film_points[size_t(i)].x, 1e-9);
    EXPECT_NEAR(back.origin.y + t * back.direction.y, film_points[size_t(i)].y, 1e-9);
    EXPECT_NEAR(dot(back.direction, -directions[size_t(i)]), 1.0, 1e-12);
  }
}

// RMS radius on the film of rays from an on-axis point, filling the front element.
double rms_spot_mm(const LensSystem& lens, double object_distance_mm) {
  const Vec3d object{0, 0, object_distance_mm};
  const double r_front = lens.surfaces()[0].aperture_radius_mm;
  double sum = 0;
  int n = 0;
  for (int i = 0; i < 64; ++i) {
    for (int j = 0; j < 64; ++j) {
      const Vec2d disk = concentric_sample_disk({(i + 0.5) / 64, (j + 0.5) / 64});
      const Vec3d target{disk.x * r_front, disk.y * r_front, lens.front_z_mm()};
      LensRay out;
      if (!lens.trace_from_scene({object, normalize(target - object)}, &out).passed()) continue;
      const double t = -out.origin.z / out.direction.z;
      const double x = out.origin.x + t * out.direction.x, y = out.origin.y + t * out.direction.y;
      sum += x * x + y * y;
      ++n;
    }
  }
  EXPECT_GT(n, 100);
  return std::sqrt(sum / n);
}

TEST(LensSystem, FocusedPointSpotIsMuchSmallerThanDefocused) {
  LensSystem lens(load_lens_file("lenses/dgauss.dat"), 36.36, 8.0);  // about f/4.3
  const double focused = rms_spot_mm(lens, 10000);
  lens.set_film_distance_mm(36.36 + 1.0);
  const double defocused = rms_spot_mm(lens, 10000);
  // Geometric defocus blur: 1 mm behind focus, a beam of ~f/4.3 is ~1/(2 N) mm in radius.
  EXPECT_GT(defocused, 0.05);
  EXPECT_LT(focused, defocused / 20);
}

}  // namespace
}  // namespace lr
