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

// One prescribed path through a glass plate at normal incidence: reflected at the rear,
// then the front face, it crosses the front (T), the rear (R), the front (R) and the rear
// (T): weight R^2 T^2 with R = ((n - 1) / (n + 1))^2, in both trace directions; with no
// reflection prescribed, T^2.
TEST(Ghosts, PrescribedPathWeighsItsReflectancesAndTransmittances) {
  const double n = 1.5, R = std::pow((n - 1) / (n + 1), 2), T = 1 - R;
  LensPrescription p;
  p.name = "plate";
  p.surfaces = {surface(0, 2, 0, 100, true), surface(0, 5, n, 100), surface(0, 0, 1, 100)};
  p.stop_index = 0;
  const LensSystem plate(p, 10);  // reflections off: the prescribed path does not need them
  LensRay out;
  const ReflectingTraceOutcome ghost = plate.trace_from_scene_along({{1, 2, 40}, {0, 0, -1}}, {2, 1}, &out);
  ASSERT_TRUE(ghost.passed());
  EXPECT_EQ(ghost.reflections, 2);
  EXPECT_NEAR(ghost.trace.transmission, R * R * T * T, 1e-15);
  EXPECT_NEAR(out.direction.z, -1, 1e-12);
  const ReflectingTraceOutcome back = plate.trace_from_film_along({{1, 2, 0}, {0, 0, 1}}, {1, 2}, &out);
  ASSERT_TRUE(back.passed());
  EXPECT_NEAR(back.trace.transmission, R * R * T * T, 1e-15);
  const ReflectingTraceOutcome direct = plate.trace_from_scene_along({{1, 2, 40}, {0, 0, -1}}, {-1, -1}, &out);
  EXPECT_EQ(direct.reflections, 0);
  EXPECT_NEAR(direct.trace.transmission, T * T, 1e-15);
  // A path whose first reflection is never met: it leaves the lens unreflected.
  EXPECT_EQ(plate.trace_from_scene_along({{1, 2, 40}, {0, 0, -1}}, {0, 1}, &out).reflections, 0);
}

// `lens plot --what ghosts`: the picture of one ghost of an on-axis point at infinity (the
// brightest below max_radius_mm, on a film twice its size) against the paraxial table, from the pixels: centroid
// on the axis (within a pixel), RMS radius rho / sqrt(2) (10% + 0.2 mm, as above, plus a
// pixel) and the energy summed over the picture relative to the direct image (15%).
void expect_picture_matches_table(const LensSystem& lens, double max_radius_mm = INFINITY) {
  std::vector<GhostPrediction> predicted = predict_ghosts(lens);
  std::erase_if(predicted, [&](const GhostPrediction& p) { return p.film_radius_mm > max_radius_mm; });
  std::stable_sort(predicted.begin(), predicted.end(),
                   [](const GhostPrediction& a, const GhostPrediction& b) { return a.relative_energy > b.relative_energy; });
  ASSERT_FALSE(predicted.empty());
  const GhostPrediction& p = predicted.front();
  GhostImageOptions options;
  options.wavelengths_nm = {550};
  options.rays_per_side = 400;
  // A film whose half-height (diagonal / sqrt(13) at 3:2) is twice the ghost's radius.
  options.film_diagonal_mm = std::max(10.0, 2 * std::sqrt(13.0) * p.film_radius_mm);
  SCOPED_TRACE(std::to_string(p.first) + "," + std::to_string(p.second));
  options.only_pair = std::array<int, 2>{p.first, p.second};
  const GhostImage image = render_ghost_image(lens, options);
  ASSERT_EQ(image.channels.size(), 1u);
  double sum = 0, mx = 0, my = 0, mr2 = 0;
  for (int row = 0; row < image.height_px; ++row)
    for (int col = 0; col < image.width_px; ++col) {
      const double v = image.channels[0][size_t(row) * size_t(image.width_px) + size_t(col)];
      const Vec2d c = ghost_image_pixel_centre_mm(image, col, row);
      sum += v, mx += v * c.x, my += v * c.y, mr2 += v * (c.x * c.x + c.y * c.y);
    }
  ASSERT_GT(sum, 0);
  const double px = image.pixel_mm;
  EXPECT_NEAR(mx / sum, 0, px);
  EXPECT_NEAR(my / sum, 0, px);
  const double rms = p.film_radius_mm / std::sqrt(2.0);
  EXPECT_NEAR(std::sqrt(mr2 / sum), rms, 0.1 * rms + 0.2 + px);
  EXPECT_NEAR(sum * px * px, p.relative_energy, 0.15 * p.relative_energy);
  ASSERT_EQ(image.ghosts.size(), 1u);
  EXPECT_NEAR(image.ghosts[0].energy, sum * px * px, 1e-9 + 1e-6 * sum * px * px);  // the whole ghost is on the film
}

TEST(GhostImage, SingletPictureMatchesTheParaxialTable) {
  expect_picture_matches_table(
      make({surface(0, 2, 0, 8, true), surface(100, 5, 1.5168, 30), surface(-100, 0, 1, 30)}, 0));
}

TEST(GhostImage, DoubletPictureMatchesTheParaxialTable) {
  expect_picture_matches_table(make({surface(0, 2, 0, 8, true), surface(61.07, 6, 1.5168, 30),
                                     surface(-44.17, 2.5, 1.6727, 30), surface(-128.9, 0, 1, 30)},
                                    0));
}

TEST(GhostImage, DoubleGaussPictureMatchesTheParaxialTable) {
  LensSystem lens(load_lens_file("lenses/dgauss.50mm.dat"), 36.1);
  lens.set_film_distance_mm(compute_paraxial_properties(lens).bfd_mm);
  lens.set_stop_diameter_mm(4);
  lens.set_reflections({.max_reflections = 2, .sensor_reflectance = 0, .default_coating = {}});
  expect_picture_matches_table(lens, 21.6);  // larger disks are cut by rims (see above)
}

// `lens draw --ghost I,J`: each drawn ray runs from the scene to the back face (surface 2),
// back to the front face (1), and forward again to the film: its hits' axial positions fall,
// rise once and fall again, the turns at the two surfaces' vertices' planes (within their
// sag), and it ends on the film within the radius asked for.
TEST(Ghosts, GhostFanFollowsItsPathToTheFilm) {
  const LensSystem lens =
      make({surface(0, 2, 0, 8, true), surface(100, 5, 1.5168, 30), surface(-100, 0, 1, 30)}, 0);
  const auto fan = trace_ghost_fan(lens, 1, 2, 3.0, 9, 30.0);
  ASSERT_EQ(fan.size(), 9u);
  const auto surfaces = lens.surfaces();
  for (const auto& ray : fan) {
    ASSERT_GE(ray.size(), 6u);  // start, stop, 1, 2 (reflect), 1 (reflect), 2, film
    int turns = 0;
    for (size_t k = 1; k + 1 < ray.size(); ++k) {
      const bool turn = (ray[k].z - ray[k - 1].z) * (ray[k + 1].z - ray[k].z) < 0;
      if (!turn) continue;
      ++turns;
      const int at = turns == 1 ? 2 : 1;
      EXPECT_NEAR(ray[k].z, surfaces[size_t(at)].vertex_z_mm, 1.0) << "turn " << turns;
    }
    EXPECT_EQ(turns, 2);
    EXPECT_EQ(ray.back().z, 0);
    EXPECT_LE(std::hypot(ray.back().x, ray.back().y), 30.0);
    EXPECT_EQ(ray.back().x, 0);  // meridional
  }
}

// Off axis the ghosts move with the field, mirrored for the opposite angle (the lens is
// rotationally symmetric), and the picture has every pair.
TEST(GhostImage, OppositeFieldAnglesGiveMirroredGhosts) {
  const LensSystem lens =
      make({surface(0, 2, 0, 8, true), surface(100, 5, 1.5168, 30), surface(-100, 0, 1, 30)}, 0);
  GhostImageOptions options;
  options.wavelengths_nm = {550};
  options.rays_per_side = 200;
  options.field_deg = 5;
  const GhostImage plus = render_ghost_image(lens, options);
  options.field_deg = -5;
  const GhostImage minus = render_ghost_image(lens, options);
  ASSERT_EQ(plus.ghosts.size(), 1u);
  ASSERT_EQ(minus.ghosts.size(), 1u);
  EXPECT_GT(std::abs(plus.ghosts[0].centroid_mm.x), 1.0);
  EXPECT_NEAR(plus.ghosts[0].centroid_mm.x, -minus.ghosts[0].centroid_mm.x, 0.02);
  EXPECT_NEAR(plus.ghosts[0].centroid_mm.y, 0, 0.02);
  EXPECT_NEAR(plus.ghosts[0].energy, minus.ghosts[0].energy, 0.01 * plus.ghosts[0].energy);
}

}  // namespace
}  // namespace lr
