// Exit-pupil sampling (issue 4): the sampler's density is what it claims (chi-square), it
// covers every rear-plane point through which light passes (so it is unbiased), it converges
// to the same irradiance as rear-element sampling (z-tests), and it wastes few rays.
// Every shipped lens (lenses/*.dat) focused at 10 m on a full-frame film (43.27 mm diagonal).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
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
#include "pupils/exit_pupil.h"
#include "support/lens_estimates.h"

namespace lr {
namespace {

constexpr double half_diagonal_mm = 0.5 * 43.27;

std::vector<std::string> shipped_lens_paths() {
  std::vector<std::string> paths;
  for (const auto& e : std::filesystem::directory_iterator("lenses"))
    if (e.is_regular_file() && e.path().extension() == ".dat") paths.push_back(e.path().string());
  std::sort(paths.begin(), paths.end());
  return paths;
}

std::shared_ptr<LensSystem> load_focused(const std::string& path, double stop_fraction) {
  auto lens = std::make_shared<LensSystem>(load_lens_file(path), 50.0);
  lens->set_film_distance_mm(film_distance_for_focus(*lens, 10.0));
  lens->set_stop_diameter_mm(stop_fraction * lens->max_stop_diameter_mm());
  return lens;
}

// A focused lens and its exit-pupil tables (default options), built once per lens and stop
// for all the tests of this binary (the fisheyes' tables take most of a second each).
struct Focused {
  std::shared_ptr<LensSystem> lens;
  std::unique_ptr<ExitPupilSampler> pupil;
};
const Focused& focused_with_tables(const std::string& path, double stop_fraction) {
  static std::map<std::pair<std::string, double>, Focused> cache;
  Focused& f = cache[{path, stop_fraction}];
  if (!f.lens) {
    f.lens = load_focused(path, stop_fraction);
    f.pupil = std::make_unique<ExitPupilSampler>(*f.lens, half_diagonal_mm);
  }
  return f;
}

bool passes(const LensSystem& lens, Vec2d film, Vec2d rear) {
  const Vec3d o{film.x, film.y, 0};
  LensRay out;
  return lens.trace_from_film({o, normalize(Vec3d{rear.x, rear.y, lens.rear_z_mm()} - o)}, &out).passed();
}

// Upper tail of chi-square with k degrees of freedom as a normal z (Wilson-Hilferty).
double chi_square_z(double chi2, double k) {
  const double v = 2.0 / (9.0 * k);
  return (std::cbrt(chi2 / k) - (1.0 - v)) / std::sqrt(v);
}

TEST(ExitPupil, SamplesFollowTheClaimedDensity) {
  // Bins on a grid that is not aligned with the tables' rotated cells; expected counts by
  // integrating pdf() over each bin (midpoint rule, 24 x 24 points per bin). alpha = 1e-3
  // (Wilson-Hilferty z > 3.09).
  for (const auto& [path, field] : {std::pair{"lenses/dgauss.dat", 0.6}, std::pair{"lenses/fisheye.10mm.dat", 0.45},
                                    std::pair{"lenses/wide.22mm.dat", 0.95}}) {
    SCOPED_TRACE(path);
    const auto& [lens, tables] = focused_with_tables(path, 1.0);
    const ExitPupilSampler& pupil = *tables;
    const double phi = 0.52;  // about 30 degrees: exercises the rotation
    const Vec2d film{field * half_diagonal_mm * std::cos(phi), field * half_diagonal_mm * std::sin(phi)};
    // Bins over the box of a first batch of samples (plus 10%), samples outside it pooled.
    Pcg32 rng(42);
    double x0 = 1e9, x1 = -1e9, y0 = 1e9, y1 = -1e9;
    for (int k = 0; k < 2000; ++k) {
      const auto smp = pupil.sample(film, {rng.next_double(), rng.next_double()});
      ASSERT_TRUE(smp.has_value());
      x0 = std::min(x0, smp->point_mm.x), x1 = std::max(x1, smp->point_mm.x);
      y0 = std::min(y0, smp->point_mm.y), y1 = std::max(y1, smp->point_mm.y);
    }
    const double mx = 0.1 * (x1 - x0), my = 0.1 * (y1 - y0);
    x0 -= mx, x1 += mx, y0 -= my, y1 += my;
    constexpr int bins = 16, sub = 24, n = 200000;
    const double bw = (x1 - x0) / bins, bh = (y1 - y0) / bins;
    std::vector<double> expected(bins * bins + 1, 0.0), observed(bins * bins + 1, 0.0);
    double inside_probability = 0;
    for (int by = 0; by < bins; ++by)
      for (int bx = 0; bx < bins; ++bx) {
        double sum = 0;
        for (int j = 0; j < sub; ++j)
          for (int i = 0; i < sub; ++i)
            sum += pupil.pdf(film, {x0 + (bx + (i + 0.5) / sub) * bw, y0 + (by + (j + 0.5) / sub) * bh});
        expected[by * bins + bx] = sum * bw * bh / (sub * sub);
        inside_probability += expected[by * bins + bx];
      }
    // The density integrates to 1 (midpoint rule over cells rotated against the bins).
    EXPECT_NEAR(inside_probability, 1.0, 5e-3);
    expected[bins * bins] = std::max(0.0, 1.0 - inside_probability);
    for (int k = 0; k < n; ++k) {
      const auto smp = pupil.sample(film, {rng.next_double(), rng.next_double()});
      ASSERT_TRUE(smp.has_value());
      // The returned pdf is the density at the returned point.
      if (k < 1000) {
        EXPECT_NEAR(smp->pdf_per_mm2, pupil.pdf(film, smp->point_mm), 1e-9 * smp->pdf_per_mm2);
      }
      const int bx = int(std::floor((smp->point_mm.x - x0) / bw)), by = int(std::floor((smp->point_mm.y - y0) / bh));
      const bool in = bx >= 0 && bx < bins && by >= 0 && by < bins;
      observed[in ? by * bins + bx : bins * bins] += 1;
    }
    // Pool bins expected below 5 counts into one.
    double chi2 = 0, pooled_e = 0, pooled_o = 0;
    int cells = 0;
    for (int b = 0; b <= bins * bins; ++b) {
      const double e = expected[b] * n;
      if (e < 5) {
        pooled_e += e;
        pooled_o += observed[b];
        continue;
      }
      chi2 += (observed[b] - e) * (observed[b] - e) / e;
      ++cells;
    }
    if (pooled_e >= 5) {
      chi2 += (pooled_o - pooled_e) * (pooled_o - pooled_e) / pooled_e;
      ++cells;
    } else {
      EXPECT_LT(pooled_o, 20);
    }
    ASSERT_GT(cells, 20);
    EXPECT_LT(chi_square_z(chi2, cells - 1), 3.09) << "chi2 " << chi2 << " dof " << cells - 1;
  }
}

TEST(ExitPupil, SurvivalAboveNinetyPercentAtFilmCentre) {
  for (const std::string& path : shipped_lens_paths())
    for (const double stop : {1.0, 0.5}) {
      SCOPED_TRACE(path + " stop fraction " + std::to_string(stop));
      const auto lens = load_focused(path, stop);
      const double centre[] = {0.0};
      const FieldSurvey survey = compute_field_survey(*lens, half_diagonal_mm, centre, 20000);
      EXPECT_GT(survey.points[0].survival_pupil, 0.90);  // standard error about 0.2%
      EXPECT_GT(survey.points[0].irradiance_sr, 0.0);
    }
}

TEST(ExitPupil, SurvivalAboveNinetyPercentWhereverLightPasses) {
  // Issue 4's target off axis too: at 101 film radii, 0, 1%, ..., 100% of the half-diagonal
  // (the fisheyes' image-circle edges, 62% and 99.5%, fall among them), wherever rear-element
  // sampling finds light, for every shipped lens open and at half stop. 20000 samples per
  // point: standard error about 0.2% at 90-95% (the tables are built for >= 94% at the ends
  // of each film-radius interval; measured worst 93.2%). The last micrometres of the
  // fisheyes' image circles: SurvivalAboveNinetyPercentUpToTheFisheyeRim.
  std::vector<double> fractions(101);
  for (size_t i = 0; i < fractions.size(); ++i) fractions[i] = double(i) / 100.0;
  for (const std::string& path : shipped_lens_paths())
    for (const double stop : {1.0, 0.5}) {
      const auto& [lens, tables] = focused_with_tables(path, stop);
      const FieldSurvey survey = compute_field_survey(*lens, *tables, fractions, 20000);
      int lit = 0;
      for (const FieldSurveyPoint& p : survey.points) {
        SCOPED_TRACE(path + " stop fraction " + std::to_string(stop) + " field " + std::to_string(p.field_fraction));
        if (p.survival_rear > 0) {
          ++lit;
          EXPECT_GT(p.survival_pupil, 0.90);
        } else {
          EXPECT_EQ(p.survival_pupil, 0.0);  // no light where rear sampling finds none (20000 rays)
        }
      }
      EXPECT_GE(lit, 62) << path;  // the fisheye.10mm's image circle ends at 62% of the half-diagonal
    }
}

TEST(ExitPupil, SurvivalAboveNinetyPercentThroughAsphericLenses) {
  // Issue 10: the shipped aspheric singlets (a conic; the same surface as an even asphere:
  // the Newton search), as SurvivalAboveNinetyPercentWhereverLightPasses, at 51 film radii.
  std::vector<double> fractions(51);
  for (size_t i = 0; i < fractions.size(); ++i) fractions[i] = double(i) / 50.0;
  for (const char* path : {"lenses/zemax/even_asphere_50mm.zmx", "lenses/zemax/plano_hyperbolic_50mm.zmx"})
    for (const double stop : {1.0, 0.5}) {
      const auto& [lens, tables] = focused_with_tables(path, stop);
      const FieldSurvey survey = compute_field_survey(*lens, *tables, fractions, 20000);
      int lit = 0;
      for (const FieldSurveyPoint& p : survey.points) {
        SCOPED_TRACE(std::string(path) + " stop fraction " + std::to_string(stop) + " field " + std::to_string(p.field_fraction));
        if (p.survival_rear > 0) {
          ++lit;
          EXPECT_GT(p.survival_pupil, 0.90);
        } else {
          EXPECT_EQ(p.survival_pupil, 0.0);
        }
      }
      EXPECT_GE(lit, 40) << path;
    }
}

const char* const kFisheyes[] = {"lenses/fisheye.10mm.dat", "lenses/fisheye.16mm.dat"};

// Film radius (mm) where a fisheye's image circle ends on the film: bisection on "some ray
// drawn from the exit-pupil tables passes" (those rays are traced, so where one passes,
// light passes; the coverage test below checks that no light passes where the tables draw
// nothing). Rear-element sampling with 50,000 rays stops finding light some 0.1-0.5 um
// inside this radius: the pupil's area goes to zero there.
double image_circle_rim_mm(const LensSystem& lens, const ExitPupilSampler& pupil) {
  auto lit = [&](double r) {
    Pcg32 rng(5);
    for (int k = 0; k < 4000; ++k)
      if (const auto s = pupil.sample({r, 0}, {rng.next_double(), rng.next_double()}); s && passes(lens, {r, 0}, s->point_mm))
        return true;
    return false;
  };
  double lo = 0.5 * half_diagonal_mm, hi = half_diagonal_mm;
  EXPECT_TRUE(lit(lo));
  EXPECT_FALSE(lit(hi)) << "the image circle should end on the film";
  for (int i = 0; i < 45; ++i) {
    const double mid = 0.5 * (lo + hi);
    (lit(mid) ? lo : hi) = mid;
  }
  return lo;
}

TEST(ExitPupil, CoversTheRimOfTheFisheyeImageCircle) {
  // The pupil is a thin sliver there and the tables are narrowest. (a) Random film radii in
  // the last 60 micrometres before the image circle ends, random rear-disk points. (b) The
  // last micrometre, where rear-disk points almost never pass: film radii at distances from
  // the rim spread evenly in log scale from 1 um to 0.3 nm, less 2 nm (some lie just beyond
  // the rim), rear points
  // drawn from the tables at a radius up to 30 nm away (a neighbouring table), moved by up
  // to 10^-4..10^-1 of the rear radius. No passing ray may have pdf 0 in either.
  for (const char* path : kFisheyes)
    for (const double stop : {1.0, 0.5}) {
      SCOPED_TRACE(std::string(path) + " stop fraction " + std::to_string(stop));
      const auto& [lens, tables] = focused_with_tables(path, stop);
      const ExitPupilSampler& pupil = *tables;
      const double rim_mm = image_circle_rim_mm(*lens, pupil);
      Pcg32 rng(11);
      int passed = 0, uncovered = 0;
      for (int k = 0; k < 300000; ++k) {
        const double r = rim_mm - 0.06 + 0.07 * rng.next_double(), phi = 2 * std::numbers::pi * rng.next_double();
        const Vec2d film{r * std::cos(phi), r * std::sin(phi)};
        const Vec2d rear = concentric_sample_disk({rng.next_double(), rng.next_double()}) * rear_sampling_radius_mm(*lens, r);
        if (!passes(*lens, film, rear)) continue;
        ++passed;
        if (pupil.pdf(film, rear) <= 0.0) ++uncovered;
      }
      EXPECT_GT(passed, 20);
      EXPECT_EQ(uncovered, 0) << "of " << passed << " passing rays (uniform rear points)";
      passed = uncovered = 0;
      for (int k = 0; k < 100000; ++k) {
        const double r = rim_mm + 2e-6 - std::pow(10.0, -3.0 - 3.5 * rng.next_double());
        const double r_draw = std::max(0.0, r + 3e-5 * (2 * rng.next_double() - 1));
        const double phi = 2 * std::numbers::pi * rng.next_double(), c = std::cos(phi), s = std::sin(phi);
        const auto drawn = pupil.sample({r_draw * c, r_draw * s}, {rng.next_double(), rng.next_double()});
        if (!drawn) continue;
        const double jitter = rear_sampling_radius_mm(*lens, r) * std::pow(10.0, -4.0 + 3.0 * rng.next_double());
        const Vec2d rear = drawn->point_mm + concentric_sample_disk({rng.next_double(), rng.next_double()}) * jitter;
        const Vec2d film{r * c, r * s};
        if (!passes(*lens, film, rear)) continue;
        ++passed;
        if (pupil.pdf(film, rear) <= 0.0) ++uncovered;
      }
      EXPECT_GT(passed, 1000);
      EXPECT_EQ(uncovered, 0) << "of " << passed << " passing rays (points near the tables' samples)";
    }
}

TEST(ExitPupil, SurvivalAboveNinetyPercentUpToTheFisheyeRim) {
  // Issue 4's target where the fisheyes' pupils vanish: 30 film radii in the last 30 um
  // before each image circle ends (24 evenly spaced from 30 um to 1 um inside, then 500,
  // 250, 120, 60, 30 and 15 nm inside), 20000 rays per mode and radius (standard error about
  // 0.2%), open and at half stop. Survival > 90% at every one of them (measured >= 91.5%;
  // it falls below 90% only within 8 nm of the rim, see docs/pupil_benchmark.md), and
  // rear-element sampling finds light at most of them (so the test is not vacuous).
  for (const char* path : kFisheyes)
    for (const double stop : {1.0, 0.5}) {
      const auto& [lens, tables] = focused_with_tables(path, stop);
      const double rim_mm = image_circle_rim_mm(*lens, *tables);
      std::vector<double> fractions;
      for (int i = 0; i < 24; ++i) fractions.push_back((rim_mm - 0.030 + 0.029 * i / 23.0) / half_diagonal_mm);
      for (const double inside_nm : {500.0, 250.0, 120.0, 60.0, 30.0, 15.0})
        fractions.push_back((rim_mm - 1e-6 * inside_nm) / half_diagonal_mm);
      const FieldSurvey survey = compute_field_survey(*lens, *tables, fractions, 20000);
      int lit = 0;
      for (const FieldSurveyPoint& p : survey.points) {
        SCOPED_TRACE(std::string(path) + " stop fraction " + std::to_string(stop) + " film radius " +
                     std::to_string(p.film_radius_mm) + " mm");
        lit += p.survival_rear > 0;
        EXPECT_GT(p.survival_pupil, 0.90) << "rear survival " << p.survival_rear;
      }
      EXPECT_GE(lit, 20) << path;
    }
}

TEST(FieldSurvey, IrradianceMatchesProjectedSolidAngleByDirections) {
  // Independent reference: cosine-weighted directions from the film point traced straight
  // through the lens; pi times the passing fraction is the projected solid angle E / L.
  // z-test at 4 sigma.
  for (const char* path : {"lenses/dgauss.dat", "lenses/wide.22mm.dat"}) {
    SCOPED_TRACE(path);
    const auto lens = load_focused(path, 1.0);
    const double fractions[] = {0.0, 0.5, 0.9};
    const FieldSurvey survey = compute_field_survey(*lens, half_diagonal_mm, fractions, 40000);
    EXPECT_DOUBLE_EQ(survey.points[0].relative_illumination, 1.0);
    for (const FieldSurveyPoint& p : survey.points) {
      const test::Estimate ref = test::projected_solid_angle_by_directions(*lens, {p.film_radius_mm, 0}, 200000, 77);
      EXPECT_NEAR(p.irradiance_sr, ref.mean, 4 * std::hypot(ref.std_error, p.irradiance_std_error_sr))
          << "field " << p.field_fraction;
      EXPECT_GT(p.irradiance_std_error_sr, 0.0);
      EXPECT_GT(p.survival_pupil, p.survival_rear);
    }
    EXPECT_LT(survey.points[2].relative_illumination, survey.points[1].relative_illumination);
    EXPECT_LT(survey.points[1].relative_illumination, 1.0);
  }
}

// Lens, stop fraction: every shipped lens fully open, and stopped down (half, and a tiny stop
// that passes few rays) for the double Gauss, the fisheye and the wide angle.
std::vector<std::pair<std::string, double>> configurations() {
  std::vector<std::pair<std::string, double>> c;
  for (const std::string& path : shipped_lens_paths()) c.push_back({path, 1.0});
  for (const char* name : {"lenses/dgauss.dat", "lenses/fisheye.10mm.dat", "lenses/wide.22mm.dat"}) {
    c.push_back({name, 0.5});
    c.push_back({name, 0.08});
  }
  return c;
}

TEST(ExitPupil, CoversEveryRearPointThatPassesLight) {
  // Unbiasedness needs pdf > 0 wherever light passes: trace random rays from random film
  // points through random points of the rear disk; no passing ray may have pdf 0.
  for (const auto& [path, stop] : configurations()) {
    SCOPED_TRACE(path + " stop fraction " + std::to_string(stop));
    const auto& [lens, tables] = focused_with_tables(path, stop);
    const ExitPupilSampler& pupil = *tables;
    Pcg32 rng(7);
    int passed = 0, uncovered = 0;
    for (int k = 0; k < 100000; ++k) {
      const double r = half_diagonal_mm * std::sqrt(rng.next_double()), phi = 2 * std::numbers::pi * rng.next_double();
      const Vec2d film{r * std::cos(phi), r * std::sin(phi)};
      const Vec2d rear = concentric_sample_disk({rng.next_double(), rng.next_double()}) * rear_sampling_radius_mm(*lens, r);
      if (!passes(*lens, film, rear)) continue;
      ++passed;
      if (pupil.pdf(film, rear) <= 0.0) ++uncovered;
    }
    EXPECT_GT(passed, 0);
    EXPECT_EQ(uncovered, 0) << "of " << passed << " passing rays";
  }
}

TEST(ExitPupil, SameIrradianceAsRearElementSampling) {
  // Two-sided z-test per film point at 4.4 sigma (about 1e-5 each; some 150 comparisons in
  // all, family-wise false alarm about 2e-3), fixed seeds. Film radii between and on table
  // boundaries (a ring artifact would show up at one of them).
  const FilmGeometry film_geometry{600, 400, 43.27};
  for (const auto& [path, stop] : configurations()) {
    const auto lens = load_focused(path, stop);
    const RealisticCamera rear = make_realistic_camera(Mat4::identity(), lens, film_geometry, LensSampling::RearElement);
    const RealisticCamera pupil = make_realistic_camera(Mat4::identity(), lens, film_geometry, LensSampling::ExitPupil);
    for (const double field : {0.0, 0.12, 0.25, 0.4, 0.5, 0.625, 0.75, 0.87, 0.97}) {
      SCOPED_TRACE(path + " stop fraction " + std::to_string(stop) + " field " + std::to_string(field));
      const Vec2d film{-field * half_diagonal_mm * 0.6, field * half_diagonal_mm * 0.8};
      const test::Estimate a = test::mean_camera_weight(rear, film, 40000, 1);
      const test::Estimate b = test::mean_camera_weight(pupil, film, 12000, 2);
      // No black ring: exit-pupil sampling is never dark where the rear disk finds light.
      if (a.mean > 0) {
        EXPECT_GT(b.mean, 0);
      }
      EXPECT_LE(std::abs(a.mean - b.mean), 4.4 * std::hypot(a.std_error, b.std_error))
          << "rear " << a.mean << " +- " << a.std_error << ", pupil " << b.mean << " +- " << b.std_error;
    }
  }
}

}  // namespace
}  // namespace lr
