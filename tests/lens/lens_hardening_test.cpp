// Hostile lens files (issue 14): the examples of tests/data/hardening/ end in a clear
// InputError or in a result, with bounded work; a UTF-8 BOM is harmless; focusing is
// numerically stable out to infinity.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <string>

#include "core/error.h"
#include "lens_files/lens_file.h"
#include "lens_files/table_file.h"
#include "optics/lens_analysis.h"
#include "pupils/exit_pupil.h"
#include "support/input_error.h"

namespace lr {
namespace {

const std::string kExamples = "tests/data/hardening/";

using test::contains;
using test::error_of;

TEST(LensHardening, ByteOrderMarkAndCrlfLoad) {
  // Thick singlet R1 = 50, R2 = -50, t = 5, n = 1.5; the lensmaker's formula
  // 1/f = (n - 1) (1/R1 - 1/R2 + (n - 1) t / (n R1 R2)) gives f = 50.8475 mm.
  const double n = 1.5, r1 = 50, r2 = -50, t = 5;
  const double f = 1 / ((n - 1) * (1 / r1 - 1 / r2 + (n - 1) * t / (n * r1 * r2)));
  const LensSystem lens(load_lens_file(kExamples + "singlet-bom-crlf.dat"), 40.0);
  EXPECT_NEAR(compute_paraxial_properties(lens).efl_mm, f, 1e-9);
  EXPECT_NEAR(f, 50.847, 5e-4);
  // A BOM anywhere but at the start is not whitespace.
  const std::string message = error_of([] { parse_lens_text("50 5 1.5 20\n\xEF\xBB\xBF-50 2 1 20\n0 0 0 16\n", "x.dat"); });
  EXPECT_TRUE(contains(message, "x.dat:2:1: expected a number")) << message;
  EXPECT_TRUE(contains(message, "\\xef\\xbb\\xbf")) << "raw bytes escaped: " << message;
}

TEST(LensHardening, OutOfRangeValuesNameTheirColumn) {
  EXPECT_TRUE(contains(error_of([] { load_lens_file(kExamples + "abort-line85-huge-values.dat"); }),
                       "abort-line85-huge-values.dat:1:7: thickness 1e+308 mm is out of range"));
  EXPECT_TRUE(contains(error_of([] { load_lens_file(kExamples + "main-tiny-radius.dat"); }),
                       "main-tiny-radius.dat:1:14: aperture diameter 1e-301 mm is out of range"));
  EXPECT_TRUE(contains(error_of([] { load_lens_file(kExamples + "segv-stackoverflow-stop-1e300.dat"); }), ":3:7: aperture"));
  EXPECT_TRUE(contains(error_of([] { load_lens_file(kExamples + "segv-stackoverflow-stop-1e-300.dat"); }), ":3:7: aperture"));
  EXPECT_TRUE(contains(error_of([] { parse_lens_text("2e9 5 1.5 20\n-50 2 1 20\n0 0 0 16\n", "r.dat"); }),
                       "r.dat:1:1: radius 2000000000 mm is out of range"));
  EXPECT_TRUE(contains(error_of([] { parse_lens_text("50 5 1e6 20\n-50 2 1 20\n0 0 0 16\n", "n.dat"); }),
                       "n.dat:1:6: refractive index 1000000 is out of range"));
}

TEST(LensHardening, RepeatedRowIsCoincidentSurfaces) {
  const std::string message = error_of([] { load_lens_file(kExamples + "abort-line91-dgauss-last-row-twice.dat"); });
  EXPECT_TRUE(contains(message, ":20:1: this surface coincides with the surface on line 19")) << message;
}

TEST(LensHardening, DivergingLensHasNoFocusButDescribesItself) {
  LensSystem lens(load_lens_file(kExamples + "abort-exitpupil-dgauss-last-radius-sign.dat"), 1.0);
  const ParaxialProperties p = compute_paraxial_properties(lens);
  EXPECT_LT(p.efl_mm, 0);
  EXPECT_LT(infinity_focus_film_distance(lens), 0);
  const std::string focus = error_of([&] { film_distance_for_focus(lens, 10.0); });
  EXPECT_TRUE(contains(focus, "abort-exitpupil-dgauss-last-radius-sign.dat: the lens forms no real image (EFL -166.")) << focus;
  EXPECT_FALSE(error_of([&] { focus_distance_for_film(lens, 50.0); }).empty());
  // At 1 mm the rear surface (R = +39.73 mm, 20 mm wide) reaches 1.279 mm toward the film:
  // its rim is behind the film plane, so the rear plane cannot be sampled.
  const double sag = 39.73 - std::sqrt(39.73 * 39.73 - 10.0 * 10.0);
  const std::string survey = error_of([&] { ExitPupilSampler(lens, 21.6); });
  EXPECT_TRUE(contains(survey, "--film: at film 1 mm the rim of the rear surface (line 19)")) << survey;
  char expected[64];
  std::snprintf(expected, sizeof expected, "more than %.6g mm", sag);
  EXPECT_TRUE(contains(survey, expected)) << survey << " (expected " << expected << ")";
  lens.set_film_distance_mm(2.0);
  EXPECT_NO_THROW(ExitPupilSampler(lens, 21.6));
}

TEST(LensHardening, SwappedRowsBuildTablesWithinTheBudget) {
  LensSystem lens(load_lens_file(kExamples + "hang-fisheye16-rows-swapped.dat"), 1.0);
  lens.set_film_distance_mm(infinity_focus_film_distance(lens));
  const ExitPupilSampler pupil(lens, 21.635);
  // 64 radial tables, at most 4 tables each (the split budget); without it this lens
  // halved every interval 16 times (hours).
  EXPECT_LE(pupil.table_count(), 4 * 64);
  EXPECT_LT(pupil.trial_rays(), 40'000'000);
}

TEST(LensHardening, HugeStopSurveyEndsWithoutRecursion) {
  // A 100 m stop behind a 20 mm singlet: the tables find (almost) nothing, the centre's
  // irradiance is 0, and the relative illumination is 0 instead of recursing forever.
  LensSystem lens(load_lens_file(kExamples + "segv-stackoverflow-stop-1e5.dat"), 1.0);
  lens.set_film_distance_mm(infinity_focus_film_distance(lens));
  const double fields[] = {0.5, 1.0};
  const FieldSurvey survey = compute_field_survey(lens, 21.6, fields, 2000);
  ASSERT_EQ(survey.points.size(), 2u);
  for (const FieldSurveyPoint& p : survey.points) EXPECT_TRUE(std::isfinite(p.relative_illumination));
}

TEST(LensHardening, EveryExampleEndsInAnErrorOrAResult) {
  for (const auto& entry : std::filesystem::directory_iterator(kExamples)) {
    if (entry.path().extension() != ".dat") continue;
    SCOPED_TRACE(entry.path().string());
    try {
      LensSystem lens(load_lens_file(entry.path().string()), 1.0);
      (void)compute_paraxial_properties(lens);
      const double infinity_mm = infinity_focus_film_distance(lens);
      if (infinity_mm > 0) lens.set_film_distance_mm(infinity_mm);
      const double fields[] = {0.0, 1.0};
      ExitPupilOptions options;
      options.radial_tables = 16;
      (void)compute_field_survey(lens, ExitPupilSampler(lens, 21.6, options), fields, 1000);
    } catch (const InputError& e) {
      EXPECT_FALSE(std::string(e.what()).empty());
    }
  }
}

// Newton's form of the lens equation, x x' = f^2, with the paraxial (matrix) EFL, BFD and
// FFD: the film lies f^2 / x behind the rear focal point for an object x in front of the
// front focal point. An independent computation (no quadratic, no real rays), solved by
// fixed-point iteration since the front focal point moves with the film.
double newton_film_mm(const ParaxialProperties& p, double distance_m) {
  if (std::isinf(distance_m)) return p.bfd_mm;
  double film = p.bfd_mm;
  for (int i = 0; i < 50; ++i) {
    const double x = distance_m * 1000.0 - (film + p.total_track_mm + p.ffd_mm);
    film = p.bfd_mm + p.efl_mm * p.efl_mm / x;
  }
  return film;
}

TEST(LensHardening, FocusIsStableOutToInfinity) {
  const LensSystem lens(load_lens_file("lenses/dgauss.dat"), 36.36);
  const ParaxialProperties p = compute_paraxial_properties(lens);
  const double infinity_mm = infinity_focus_film_distance(lens);
  const double inf = std::numeric_limits<double>::infinity();
  const double distances_m[] = {1e3, 1e6, 1e12, 1e15, inf};
  double previous = INFINITY;
  for (const double d : distances_m) {
    SCOPED_TRACE(d);
    const double film = film_distance_for_focus(lens, d);
    // The thick-lens fit and the paraxial matrices agree to ~1e-7 relative (the near-axis
    // rays' aberration); the textbook root lost 0.017 mm at 1e12 m.
    EXPECT_NEAR(film, newton_film_mm(p, d), 2e-5);
    // Monotone (strictly while f^2 / D is above the film distance's rounding, 7e-15 mm)
    // and converging to the infinity focus.
    if (d <= 1e12) {
      EXPECT_LT(film, previous);
    }
    EXPECT_LE(film, previous);
    EXPECT_GE(film, infinity_mm);
    EXPECT_NEAR(film - infinity_mm, p.efl_mm * p.efl_mm / (d * 1000.0), 1e-3 * p.efl_mm * p.efl_mm / (d * 1000.0) + 1e-13);
    previous = film;
  }
  EXPECT_NEAR(film_distance_for_focus(lens, 1e12), 36.106, 5e-4);  // DESIGN.md §4: BFD 36.106 mm
  EXPECT_EQ(film_distance_for_focus(lens, inf), infinity_mm);
  EXPECT_NEAR(film_distance_for_focus(lens, 1e30), infinity_mm, 1e-12);  // not "closer than dgauss can focus"
  // The inverse, where the film distance resolves the object distance.
  EXPECT_NEAR(focus_distance_for_film(lens, film_distance_for_focus(lens, 1e3)), 1e3, 1e-3);
  EXPECT_EQ(focus_distance_for_film(lens, infinity_mm), inf);
  EXPECT_FALSE(error_of([&] { film_distance_for_focus(lens, 0.0); }).empty());
  EXPECT_FALSE(error_of([&] { film_distance_for_focus(lens, NAN); }).empty());
}

}  // namespace
}  // namespace lr
