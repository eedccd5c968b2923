// Ghost images (issue 26): the traced ghosts of an on-axis point at infinity (a collimated
// beam traced scene -> film with two reflections) against the paraxial ghost table's
// prediction: size on the film and energy relative to the direct image, through a singlet,
// a cemented doublet and the double Gauss.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "lens_files/lens_file.h"
#include "lens_tools/ghosts.h"
#include "optics/lens_analysis.h"

namespace lr {
namespace {

LensSurfaceSpec surface(double radius, double thickness, double ior, double aperture, bool stop = false) {
  LensSurfaceSpec s;
  s.radius_mm = radius;
  s.thickness_mm = thickness;
  s.ior = ior;
  s.aperture_diameter_mm = aperture;
  s.is_stop = stop;
  return s;
}

LensSystem make(std::vector<LensSurfaceSpec> rows, int stop) {
  LensPrescription p;
  p.name = "ghost test";
  p.surfaces = std::move(rows);
  p.stop_index = stop;
  LensSystem lens(p, 50);
  lens.set_film_distance_mm(compute_paraxial_properties(lens).bfd_mm);
  lens.set_reflections({.max_reflections = 2, .sensor_reflectance = 0, .default_coating = {}});
  return lens;
}

// Traced against predicted, for the ghosts bright enough to measure (relative energy above
// 1e-4, at least 200 rays) and, for the double Gauss, on a full-frame film (paraxial radius
// below its 21.6 mm half-diagonal: its larger disks are cut by rims the paraxial heights do
// not see). A uniform disk of radius rho has the RMS radius rho / sqrt(2); real rays add
// aberrations, so the size may differ by 10% plus 0.2 mm (a ghost focused near the film is
// its aberration blur, not the paraxial point) and the energy (normal-incidence reflectances against the real
// angles, real rims against the paraxial heights) by 15%, each plus 4 standard errors of
// the traced estimate. The beam covers every predicted ghost's entrance radius.
void expect_ghosts_match(const LensSystem& lens, int rays_per_side, int expected_at_least, double max_radius_mm = INFINITY) {
  const std::vector<GhostPrediction> predicted = predict_ghosts(lens);
  double beam = 0.5 * compute_paraxial_properties(lens).entrance_pupil_diameter_mm;
  for (const GhostPrediction& p : predicted) beam = std::max(beam, p.entrance_radius_mm);
  const GhostTrace traced = trace_ghosts(lens, 0.0, rays_per_side, 550, 1, 1.05 * beam);
  int checked = 0;
  for (const GhostPrediction& p : predicted) {
    if (p.relative_energy < 1e-4 || p.film_radius_mm > max_radius_mm) continue;
    const TracedGhost* t = nullptr;
    for (const TracedGhost& g : traced.ghosts)
      if (g.first == p.first && g.second == p.second) t = &g;
    ASSERT_NE(t, nullptr) << p.first << "," << p.second;
    if (t->rays < 200) continue;
    SCOPED_TRACE(std::to_string(p.first) + "," + std::to_string(p.second));
    const double rms = p.film_radius_mm / std::sqrt(2.0), n = double(t->rays);
    EXPECT_NEAR(t->centroid_mm.x, 0, 4 * rms / std::sqrt(n) + 1e-3);
    EXPECT_NEAR(t->centroid_mm.y, 0, 4 * rms / std::sqrt(n) + 1e-3);
    EXPECT_NEAR(t->rms_radius_mm, rms, (0.1 + 4 / std::sqrt(2 * n)) * rms + 0.2);
    EXPECT_NEAR(t->energy / traced.direct_energy, p.relative_energy, (0.15 + 4 / std::sqrt(n)) * p.relative_energy);
    ++checked;
  }
  EXPECT_GE(checked, expected_at_least);
}

TEST(Ghosts, SingletGhostMatchesTheParaxialPrediction) {
  // A biconvex N-BK7 singlet, f ~ 97 mm, stopped to 8 mm in front: one ghost (back face,
  // then front face).
  const LensSystem lens = make({surface(0, 2, 0, 8, true), surface(100, 5, 1.5168, 30), surface(-100, 0, 1, 30)}, 0);
  const auto predicted = predict_ghosts(lens);
  ASSERT_EQ(predicted.size(), 1u);
  expect_ghosts_match(lens, 500, 1);
}

TEST(Ghosts, DoubletGhostsMatchTheParaxialPrediction) {
  // A cemented achromat (N-BK7 / SF5, f ~ 100 mm) at f/12: three surfaces, three ghosts, of
  // which the two off the cemented interface (R ~ 0.2%) are too faint to measure here.
  const LensSystem lens = make({surface(0, 2, 0, 8, true), surface(61.07, 6, 1.5168, 30), surface(-44.17, 2.5, 1.6727, 30),
                                surface(-128.9, 0, 1, 30)},
                               0);
  EXPECT_EQ(predict_ghosts(lens).size(), 3u);
  expect_ghosts_match(lens, 800, 1);
}

TEST(Ghosts, DoubleGaussGhostsMatchTheParaxialPrediction) {
  LensSystem lens(load_lens_file("lenses/dgauss.50mm.dat"), 36.1);
  lens.set_film_distance_mm(compute_paraxial_properties(lens).bfd_mm);
  lens.set_stop_diameter_mm(4);  // about f/11: the ghosts are near-paraxial
  lens.set_reflections({.max_reflections = 2, .sensor_reflectance = 0, .default_coating = {}});
  // 10 reflecting surfaces: 45 pairs.
  EXPECT_EQ(predict_ghosts(lens).size(), 45u);
  expect_ghosts_match(lens, 1000, 20, 21.6);
}

}  // namespace
}  // namespace lr
