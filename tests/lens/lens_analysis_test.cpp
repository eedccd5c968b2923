// First-order optics against independent computations: the lensmaker's formula, a
// y-nu trace written here from the printed prescription, the README's reference values.
#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"
#include "lens_files/lens_file.h"
#include "lens_files/table_file.h"
#include "optics/lens_analysis.h"

namespace lr {
namespace {

// Independent paraxial trace (Smith, Modern Optical Engineering §3.3), written from the
// double Gauss table of lenses/dgauss.dat: n'u' = nu - y (n' - n)/R, y' = y + t u'.
struct Row {
  double r, t, n, ap;
};
const Row kDgauss[] = {{29.475, 3.76, 1.67, 25.2},   {84.83, 0.12, 1, 25.2},  {19.275, 4.025, 1.67, 23},
                       {40.77, 3.275, 1.699, 23},    {12.75, 5.705, 1, 18},   {0, 4.5, 1, 17.1},
                       {-14.495, 1.18, 1.603, 17},   {40.77, 6.065, 1.658, 20}, {-20.385, 0.19, 1, 20},
                       {437.065, 3.22, 1.717, 20},   {-39.73, 0, 1, 20}};

struct YNu {
  double y, u;  // after the last surface, in air
};
YNu trace_y_nu(double y, double u, int first, int last) {
  double n = 1;
  for (int i = first; i <= last; ++i) {
    const Row& s = kDgauss[i];
    const double nu = n * u - (s.r == 0 ? 0 : y * (s.n - n) / s.r);
    u = nu / s.n;
    n = s.n;
    if (i < last) y += s.t * u;
  }
  return {y, u};
}

TEST(LensAnalysis, ThickSingletMatchesLensmakersFormula) {
  // Biconvex singlet behind a stop: R1 = 50, R2 = -80, t = 6, n = 1.5.
  const double r1 = 50, r2 = -80, t = 6, n = 1.5;
  const LensSystem lens(parse_lens_text("0 2 0 10\n50 6 1.5 20\n-80 0 1 20\n", "singlet.dat"), 90);
  const ParaxialProperties p = compute_paraxial_properties(lens);
  // Lensmaker (thick lens): 1/f = (n-1) [1/R1 - 1/R2 + (n-1) t / (n R1 R2)].
  const double f = 1 / ((n - 1) * (1 / r1 - 1 / r2 + (n - 1) * t / (n * r1 * r2)));
  // Rear principal plane -f (n-1) t / (n R1) from the rear vertex (toward the film).
  const double bfd = f - f * (n - 1) * t / (n * r1);
  const double ffd = f + f * (n - 1) * t / (n * r2);
  EXPECT_NEAR(p.efl_mm, f, 1e-9);
  EXPECT_NEAR(p.bfd_mm, bfd, 1e-9);
  EXPECT_NEAR(p.ffd_mm, ffd - 2, 1e-9);  // measured from the front vertex, the stop 2 mm ahead
  // The real-ray (thick-lens) infinity focus agrees to the near-axis ray's aberration.
  EXPECT_NEAR(infinity_focus_film_distance(lens), bfd, 1e-5);
}

TEST(LensAnalysis, DoubleGaussParaxialMatchesIndependentTrace) {
  const YNu marginal = trace_y_nu(1, 0, 0, 10);
  const double efl = -1 / marginal.u;
  const double bfd = -marginal.y / marginal.u;
  // Reference values: ../shared/reference-lenses/README.md, DESIGN.md §4.
  EXPECT_NEAR(efl, 50.358, 5e-4);
  EXPECT_NEAR(bfd, 36.106, 5e-4);
  const ParaxialProperties p = compute_paraxial_properties(LensSystem(load_lens_file("lenses/dgauss.dat"), 36.36));
  EXPECT_NEAR(p.efl_mm, efl, 1e-9);
  EXPECT_NEAR(p.bfd_mm, bfd, 1e-9);
  EXPECT_NEAR(p.ffd_mm, 27.122, 5e-4);
  EXPECT_NEAR(p.total_track_mm, 32.04, 1e-12);
  // Pupils (README): EP 24.81 mm, 19.95 behind the front vertex; XP 26.54 mm, 17.77 in front of the rear vertex.
  EXPECT_NEAR(p.entrance_pupil_diameter_mm, 24.81, 5e-3);
  EXPECT_NEAR(p.entrance_pupil_position_mm, 19.95, 5e-3);
  EXPECT_NEAR(p.exit_pupil_diameter_mm, 26.54, 5e-3);
  EXPECT_NEAR(p.exit_pupil_position_mm, -17.77, 5e-3);
  EXPECT_NEAR(p.f_number_open, 2.03, 5e-3);
  EXPECT_EQ(p.limiting_surface, 2);  // README: row 3 (diameter 23) clips the paraxial beam first
  // Entrance pupil from the independent trace: a chief ray from the stop's centre, traced
  // backward, is the stop imaged by the front group (Smith §6.4). Equivalent forward form:
  // the front group maps (y, u) at the front vertex to the stop; solve for the axis crossing.
  const YNu a = trace_y_nu(1, 0, 0, 4), b = trace_y_nu(0, 1, 0, 4);
  const double ya = a.y + 5.705 * a.u, yb = b.y + 5.705 * b.u;  // heights at the stop
  EXPECT_NEAR(p.entrance_pupil_position_mm, yb / ya, 1e-9);
  EXPECT_NEAR(p.entrance_pupil_diameter_mm, 17.1 / ya, 1e-9);
}

// Gauss' lens equation with the independent paraxial data, object distance from the film.
double independent_film_for_focus(double distance_mm) {
  const YNu fwd = trace_y_nu(1, 0, 0, 10);
  const double f = -1 / fwd.u, bfd = -fwd.y / fwd.u;
  // Front focal distance by the symmetric formula: trace from the front focal point.
  // Using the system matrix: FFD = D f where D = du_out/du_in for y_in = 0.
  const YNu chief = trace_y_nu(0, 1, 0, 10);
  const double ffd = chief.u * f;
  const double track = 32.04;
  // Principal planes relative to the rear vertex (+ toward the scene).
  const double h_front = track - (f - ffd);  // H is f - ffd behind the front vertex
  const double h_rear = -(bfd - f);          // H' is bfd - f behind the rear vertex
  // 1/(D - F - h_front) + 1/(F + h_rear) = 1/f, solved by bisection on F near bfd.
  double lo = bfd, hi = bfd + 20;
  for (int i = 0; i < 200; ++i) {
    const double film = 0.5 * (lo + hi);
    const double g = 1 / (distance_mm - film - h_front) + 1 / (film + h_rear) - 1 / f;
    (g > 0 ? lo : hi) = film;
  }
  return 0.5 * (lo + hi);
}

TEST(LensAnalysis, FocusAtTenMetresGivesTheUsageLineFilmDistance) {
  const LensSystem lens(load_lens_file("lenses/dgauss.dat"), 36.36);
  const double film = film_distance_for_focus(lens, 10.0);
  EXPECT_NEAR(film, 36.362, 1e-3);  // DESIGN.md §4: `--film 36.36`
  EXPECT_NEAR(film, independent_film_for_focus(10000.0), 1e-5);
  EXPECT_NEAR(film_distance_for_focus(lens, 2.0), independent_film_for_focus(2000.0), 1e-5);
  EXPECT_NEAR(infinity_focus_film_distance(lens), 36.106, 5e-4);
  // The inverse.
  EXPECT_NEAR(focus_distance_for_film(lens, film), 10.0, 1e-6);
  EXPECT_EQ(focus_distance_for_film(lens, 36.0), INFINITY);
  // Closer than the lens can focus (about 4 f).
  EXPECT_THROW(film_distance_for_focus(lens, 0.1), InputError);
}

TEST(LensAnalysis, BestFocusMovesWithSphericalAberrationAndConvergesStoppedDown) {
  LensSystem lens(load_lens_file("lenses/dgauss.dat"), 36.36);
  const double thick = film_distance_for_focus(lens, 10.0);
  const double open = best_focus_film_distance(lens, 10.0);
  EXPECT_LT(std::abs(open - thick), 0.5);
  EXPECT_GT(std::abs(open - thick), 1e-3);  // f/2: spherical aberration shifts the best focus
  lens.set_stop_diameter_mm(1.0);            // ~f/35: the paraxial zone only
  const double stopped = best_focus_film_distance(lens, 10.0);
  EXPECT_NEAR(stopped, thick, 0.01);
  EXPECT_LT(std::abs(stopped - thick), std::abs(open - thick));
}

TEST(LensAnalysis, StopDiameterForFNumber) {
  LensSystem lens(load_lens_file("lenses/dgauss.dat"), 36.36);
  const double d = stop_diameter_for_f_number(lens, 4.0);
  lens.set_stop_diameter_mm(d);
  EXPECT_NEAR(compute_paraxial_properties(lens).f_number, 4.0, 1e-9);
  try {
    stop_diameter_for_f_number(lens, 1.4);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("--fstop: f/1.4 needs a stop of ", 0), 0u) << e.what();
  }
}

}  // namespace
}  // namespace lr
