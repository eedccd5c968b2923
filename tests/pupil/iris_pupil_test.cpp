// The iris in the tracers and the exit-pupil tables (issue 11): the stop test follows the
// blades in the scalar and the batch tracer alike, the mask's transmission reaches the camera
// weight, and the tables built with the iris in place cover every passing ray, pass >= 90% of
// their rays wherever light passes (5 and 6 blades) and converge to the same irradiance as
// rear-element sampling. Film points at all angles: the iris is not rotationally symmetric.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <memory>
#include <numbers>
#include <string>
#include <tuple>
#include <vector>

#include "camera/camera.h"
#include "camera/camera_factory.h"
#include "core/rng.h"
#include "core/sampling.h"
#include "lens_files/lens_file.h"
#include "optics/lens_analysis.h"
#include "pupils/exit_pupil.h"
#include "support/lens_estimates.h"

namespace lr {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double half_diagonal_mm = 0.5 * 43.27;

std::shared_ptr<LensSystem> load_focused(const std::string& path, double stop_fraction, const IrisShape& iris,
                                         std::shared_ptr<const TransmissionMask> mask = nullptr) {
  auto lens = std::make_shared<LensSystem>(load_lens_file(path), 50.0);
  lens->set_film_distance_mm(film_distance_for_focus(*lens, 10.0));
  lens->set_stop_diameter_mm(stop_fraction * lens->max_stop_diameter_mm());
  lens->set_iris(iris, std::move(mask));
  return lens;
}

struct Focused {
  std::shared_ptr<LensSystem> lens;
  std::unique_ptr<ExitPupilSampler> pupil;
};
// Lens and tables built once per configuration for the whole binary.
const Focused& focused_with_tables(const std::string& path, double stop_fraction, int blades, double rotation = 0,
                                   double curvature = 0) {
  static std::map<std::tuple<std::string, double, int, double, double>, Focused> cache;
  Focused& f = cache[{path, stop_fraction, blades, rotation, curvature}];
  if (!f.lens) {
    f.lens = load_focused(path, stop_fraction, {.blades = blades, .rotation_deg = rotation, .curvature = curvature});
    f.pupil = std::make_unique<ExitPupilSampler>(*f.lens, half_diagonal_mm);
  }
  return f;
}

LensRay film_ray(const LensSystem& lens, Vec2d film, Vec2d rear) {
  const Vec3d o{film.x, film.y, 0};
  return {o, normalize(Vec3d{rear.x, rear.y, lens.rear_z_mm()} - o)};
}

TEST(IrisTrace, NoIrisOptionKeepsThePlainStop) {
  auto lens = load_focused("lenses/dgauss.dat", 0.5, {});
  EXPECT_EQ(lens->iris(), nullptr);
  lens->set_iris({.blades = 6});
  ASSERT_NE(lens->iris(), nullptr);
  EXPECT_EQ(lens->iris()->equivalent_diameter_mm(), lens->stop_diameter_mm());
  lens->set_stop_diameter_mm(0.3 * lens->max_stop_diameter_mm());  // the iris follows the stop
  EXPECT_EQ(lens->iris()->equivalent_diameter_mm(), lens->stop_diameter_mm());
  lens->set_iris({});
  EXPECT_EQ(lens->iris(), nullptr);
}

TEST(IrisTrace, StopTestFollowsTheBladesInScalarAndBatchTracers) {
  // Rays from random film points through random rear points: where the scalar trace crosses
  // the stop inside the bounding circle, it passes the stop exactly when the iris says so;
  // the batch tracer gives the same fates, surfaces and transmissions.
  const auto mask = std::make_shared<const TransmissionMask>(TransmissionMask::make_builtin("gaussian"));
  for (const IrisShape shape : {IrisShape{.blades = 5, .rotation_deg = 20}, IrisShape{.blades = 7, .curvature = 0.5}}) {
    const auto lens = load_focused("lenses/dgauss.dat", 0.4, shape, mask);
    const Iris& iris = *lens->iris();
    Pcg32 rng(3);
    int blocked_by_blades = 0, passed = 0;
    LensRayBatch batch;
    std::vector<TraceOutcome> scalar;
    std::vector<LensHit> path;
    for (int k = 0; k < 16384; ++k) {
      const double r = 0.5 * half_diagonal_mm * rng.next_double(), phi = 2 * kPi * rng.next_double();
      const Vec2d film{r * std::cos(phi), r * std::sin(phi)};
      const Vec2d rear = concentric_sample_disk({rng.next_double(), rng.next_double()}) * rear_sampling_radius_mm(*lens, r);
      const LensRay ray = film_ray(*lens, film, rear);
      path.clear();
      LensRay out;
      const TraceOutcome o = lens->trace_from_film(ray, &out, &path);
      for (const LensHit& hit : path)
        if (hit.surface == lens->stop_index()) {
          const double r2 = hit.point.x * hit.point.x + hit.point.y * hit.point.y;
          if (r2 > iris.outer_radius_mm() * iris.outer_radius_mm()) continue;
          EXPECT_EQ(hit.fate == RayFate::Passed, iris.inside(hit.point.x, hit.point.y));
          if (hit.fate == RayFate::Passed && o.passed()) {
            EXPECT_EQ(o.transmission, iris.mask_transmission(hit.point.x, hit.point.y));
          }
          blocked_by_blades += hit.fate == RayFate::BlockedByStop;
        }
      passed += o.passed();
      scalar.push_back(o);
      batch.set(k % LensRayBatch::kCapacity, ray);
      if (k % LensRayBatch::kCapacity == LensRayBatch::kCapacity - 1) {
        batch.count = LensRayBatch::kCapacity;
        lens->trace_from_film_batch(batch);
        for (int j = 0; j < batch.count; ++j) {
          const TraceOutcome& s = scalar[size_t(k + 1 - batch.count + j)];
          EXPECT_EQ(batch.fate[j], s.fate);
          EXPECT_EQ(batch.surface[j], s.surface);
          if (s.passed()) {
            EXPECT_NEAR(batch.transmission[j], s.transmission, 1e-6);
          }
        }
      }
    }
    EXPECT_GT(blocked_by_blades, 50);
    EXPECT_GT(passed, 500);
  }
}

TEST(IrisTrace, MaskTransmissionMultipliesTheCameraWeight) {
  // A constant 0.5 mask halves every camera ray's weight, exactly (same samples).
  const FilmGeometry film{60, 40, 43.27};
  const auto plain = load_focused("lenses/dgauss.dat", 0.5, {.blades = 6});
  const auto masked = load_focused("lenses/dgauss.dat", 0.5, {.blades = 6},
                                   std::make_shared<const TransmissionMask>(1, 1, std::vector<float>{0.5f}, "half"));
  for (const LensSampling sampling : {LensSampling::RearElement, LensSampling::ExitPupil}) {
    const RealisticCamera a = make_realistic_camera(Mat4::identity(), plain, film, sampling);
    const RealisticCamera b = make_realistic_camera(Mat4::identity(), masked, film, sampling);
    std::vector<CameraSample> samples;
    Pcg32 rng(4);
    for (int i = 0; i < 2000; ++i)
      samples.push_back({{60 * rng.next_double(), 40 * rng.next_double()}, {rng.next_double(), rng.next_double()}});
    std::vector<std::optional<CameraRay>> ra(samples.size()), rb(samples.size());
    generate_rays_batch(a, samples, ra);
    generate_rays_batch(b, samples, rb);
    int n = 0;
    for (size_t i = 0; i < samples.size(); ++i) {
      ASSERT_EQ(ra[i].has_value(), rb[i].has_value());
      if (!ra[i]) continue;
      EXPECT_EQ(rb[i]->weight, 0.5f * ra[i]->weight);
      const auto la = generate_lens_ray(a, film_point_mm(a, samples[i].raster), samples[i].lens);
      const auto lb = generate_lens_ray(b, film_point_mm(b, samples[i].raster), samples[i].lens);
      ASSERT_TRUE(la && lb);
      EXPECT_EQ(lb->weight, 0.5 * la->weight);
      ++n;
    }
    EXPECT_GT(n, 300);
  }
}

// 5- and 6-blade irises, stopped down so the blades show (and, for the double Gauss, nearly
// open so that the housing clips their corners), on lenses with strong vignetting.
struct IrisConfig {
  const char* lens;
  double stop_fraction;
  int blades;
  double rotation, curvature;
};
const IrisConfig kConfigs[] = {
    {"lenses/dgauss.dat", 0.5, 6, 0, 0},     {"lenses/dgauss.dat", 0.95, 5, 10, 0},
    {"lenses/wide.22mm.dat", 0.5, 5, 0, 0},  {"lenses/wide.22mm.dat", 0.6, 6, 15, 0.3},
    {"lenses/fisheye.10mm.dat", 0.5, 6, 0, 0},
};
std::string name(const IrisConfig& c) {
  return std::string(c.lens) + " stop " + std::to_string(c.stop_fraction) + ", " + std::to_string(c.blades) +
         " blades at " + std::to_string(c.rotation) + " deg, curvature " + std::to_string(c.curvature);
}
const Focused& tables_for(const IrisConfig& c) {
  return focused_with_tables(c.lens, c.stop_fraction, c.blades, c.rotation, c.curvature);
}

TEST(IrisPupil, SampledPdfIsThePdfAtTheSampleForEveryAngle) {
  // Every bin of corner angles, mirrored or not: pdf() finds the table that sample() used.
  for (const IrisConfig& c : kConfigs) {
    SCOPED_TRACE(name(c));
    const auto& [lens, pupil] = tables_for(c);
    EXPECT_GT(pupil->angle_bins(), 2);
    EXPECT_EQ(pupil->table_sets(), pupil->angle_bins() / 2 + 1);
    Pcg32 rng(8);
    int sampled = 0;
    for (int k = 0; k < 4000; ++k) {
      const double r = half_diagonal_mm * std::sqrt(rng.next_double()), phi = 2 * kPi * rng.next_double();
      const Vec2d film{r * std::cos(phi), r * std::sin(phi)};
      const auto s = pupil->sample(film, {rng.next_double(), rng.next_double()});
      if (!s) continue;
      ++sampled;
      ASSERT_NEAR(s->pdf_per_mm2, pupil->pdf(film, s->point_mm), 1e-9 * s->pdf_per_mm2) << r << " mm at " << phi;
    }
    EXPECT_GT(sampled, 1000);
  }
}

TEST(IrisPupil, CoversEveryRearPointThatPassesLight) {
  // Unbiasedness: no ray that passes the lens (and the iris) may have pdf 0.
  for (const IrisConfig& c : kConfigs) {
    SCOPED_TRACE(name(c));
    const auto& [lens, pupil] = tables_for(c);
    Pcg32 rng(7);
    int passed = 0, uncovered = 0;
    for (int k = 0; k < 100000; ++k) {
      const double r = half_diagonal_mm * std::sqrt(rng.next_double()), phi = 2 * kPi * rng.next_double();
      const Vec2d film{r * std::cos(phi), r * std::sin(phi)};
      const Vec2d rear = concentric_sample_disk({rng.next_double(), rng.next_double()}) * rear_sampling_radius_mm(*lens, r);
      LensRay out;
      if (!lens->trace_from_film(film_ray(*lens, film, rear), &out).passed()) continue;
      ++passed;
      if (pupil->pdf(film, rear) <= 0.0) ++uncovered;
    }
    EXPECT_GT(passed, 500);
    EXPECT_EQ(uncovered, 0) << "of " << passed << " passing rays";
  }
}

TEST(IrisPupil, SurvivalAboveNinetyPercentWhereverLightPasses) {
  // Issue 11's target: at 21 film radii (0 to 100% of the half-diagonal) x 12 angles (not
  // aligned with the bins), 4096 rays drawn from the tables per point (standard error about
  // 0.4%), wherever 4096 rear-disk rays find light. Measured worst 91.8% (the double Gauss
  // nearly open, 5 blades clipped by the housing).
  for (const IrisConfig& c : kConfigs) {
    SCOPED_TRACE(name(c));
    const auto& [lens, pupil] = tables_for(c);
    Pcg32 rng(12);
    double worst = 1.0;
    int lit = 0;
    LensRayBatch batch;
    for (int ri = 0; ri <= 20; ++ri)
      for (int ai = 0; ai < 12; ++ai) {
        const double r = half_diagonal_mm * ri / 20.0, phi = 2 * kPi * (ai + 0.37) / 12;
        const Vec2d film{r * std::cos(phi), r * std::sin(phi)};
        int rear_passed = 0, drawn = 0, pupil_passed = 0;
        for (int b = 0; b < 64; ++b) {
          batch.count = LensRayBatch::kCapacity;
          for (int j = 0; j < batch.count; ++j)
            batch.set(j, film_ray(*lens, film,
                                  concentric_sample_disk({rng.next_double(), rng.next_double()}) *
                                      rear_sampling_radius_mm(*lens, r)));
          lens->trace_from_film_batch(batch);
          for (int j = 0; j < batch.count; ++j) rear_passed += batch.fate[j] == RayFate::Passed;
          batch.count = 0;
          for (int j = 0; j < LensRayBatch::kCapacity; ++j)
            if (const auto s = pupil->sample(film, {rng.next_double(), rng.next_double()}))
              batch.set(batch.count++, film_ray(*lens, film, s->point_mm));
          drawn += LensRayBatch::kCapacity;
          lens->trace_from_film_batch(batch);
          for (int j = 0; j < batch.count; ++j) pupil_passed += batch.fate[j] == RayFate::Passed;
        }
        if (rear_passed == 0) continue;
        ++lit;
        const double survival = double(pupil_passed) / drawn;
        worst = std::min(worst, survival);
        EXPECT_GT(survival, 0.90) << "film " << r << " mm at " << phi * 180 / kPi << " deg";
      }
    EXPECT_GT(lit, 100);
    std::printf("%s: worst survival %.4f, %d angle bins, %d tables in bin 0, built in %.2f s\n", name(c).c_str(), worst,
                pupil->angle_bins(), pupil->table_count(), pupil->build_seconds());
  }
}

TEST(IrisPupil, SameIrradianceAsRearElementSampling) {
  // Two-sided z-tests at 4.4 sigma (as ExitPupil.SameIrradianceAsRearElementSampling), film
  // points at several radii and angles; the projected solid angle through the iris by
  // cosine-weighted directions is a third, camera-free estimate.
  const FilmGeometry film_geometry{600, 400, 43.27};
  for (const IrisConfig& c : kConfigs) {
    const auto& [lens, pupil_tables] = tables_for(c);
    const RealisticCamera rear = make_realistic_camera(Mat4::identity(), lens, film_geometry, LensSampling::RearElement);
    RealisticCamera pupil = rear;
    pupil.sampling = LensSampling::ExitPupil;
    pupil.pupil = std::shared_ptr<const ExitPupilSampler>(lens, pupil_tables.get());  // the cached tables
    int k = 0;
    for (const double field : {0.0, 0.3, 0.6, 0.85, 0.97}) {
      const double phi = 0.7 + 1.3 * k++;
      SCOPED_TRACE(name(c) + " field " + std::to_string(field) + " at " + std::to_string(phi) + " rad");
      const Vec2d film{field * half_diagonal_mm * std::cos(phi), field * half_diagonal_mm * std::sin(phi)};
      const test::Estimate a = test::mean_camera_weight(rear, film, 40000, 1);
      const test::Estimate b = test::mean_camera_weight(pupil, film, 12000, 2);
      if (a.mean > 0) {
        EXPECT_GT(b.mean, 0);
      }
      EXPECT_LE(std::abs(a.mean - b.mean), 4.4 * std::hypot(a.std_error, b.std_error))
          << "rear " << a.mean << " +- " << a.std_error << ", pupil " << b.mean << " +- " << b.std_error;
      if (field == 0.3) {
        const test::Estimate d = test::projected_solid_angle_by_directions(*lens, film, 100000, 5);
        EXPECT_LE(std::abs(d.mean - b.mean), 4.4 * std::hypot(d.std_error, b.std_error));
      }
    }
  }
}

}  // namespace
}  // namespace lr
