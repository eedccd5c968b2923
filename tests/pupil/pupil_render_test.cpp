// Issue 4 at the image level: rear-element and exit-pupil sampling render the same image
// through lr::render_image (the whole camera path: film mapping, table lookup, rotation to
// the film point, weight), fully open, stopped down and with the fisheye, and no region is
// black in one mode and lit in the other (the ring artifact of pbrt-v3 #162).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "../render/test_scenes.h"
#include "camera/camera_factory.h"
#include "lens_files/lens_file.h"
#include "optics/lens_analysis.h"
#include "optics/lens_system.h"
#include "render/renderer.h"
#include "scene/accel.h"

namespace lr {
namespace {

constexpr int kWidth = 48, kHeight = 32, kBlock = 8;
constexpr int kBlocksX = kWidth / kBlock, kBlocksY = kHeight / kBlock;

// A 4 x 4 checkerboard wall of Lambertian quads (albedo 0.8 / 0.2) 2 m in front of the film,
// 2.4 m wide, under a constant environment of radiance 1. The wall is unoccluded, so its
// radiance is its albedo; around it the environment is 1. The image is that pattern,
// defocused and multiplied by the lens's relative illumination: structure in every block
// of the dgauss frame, and the fisheye's dark corners outside its image circle.
Scene checker_scene() {
  Scene s;
  s.environment.constant = {1, 1, 1};
  const int light = test::add_material(s, test::lambertian({0.8f, 0.8f, 0.8f}));
  const int dark = test::add_material(s, test::lambertian({0.2f, 0.2f, 0.2f}));
  constexpr float kSize = 0.6f;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      test::add_quad(s, {-1.2f + kSize * float(i), -1.2f + kSize * float(j), -2.0f}, {kSize, 0, 0}, {0, kSize, 0},
                     (i + j) % 2 ? light : dark);  // faces +z, toward the camera
  return s;
}

struct TwoRenders {
  ImageRgb a, b;
  double survival = 0;
};

TwoRenders render_twice(const Accel& accel, const RealisticCamera& camera, int spp) {
  RenderSettings rs;
  rs.width = kWidth;
  rs.height = kHeight;
  rs.spp = spp;
  rs.max_depth = 2;
  rs.quiet = true;
  rs.threads = 2;
  TwoRenders out;
  rs.seed = 11;
  const RenderResult a = render_image(accel, camera, rs);
  rs.seed = 12;  // independent: the Sobol scramble is keyed on the seed
  const RenderResult b = render_image(accel, camera, rs);
  out.a = a.image;
  out.b = b.image;
  out.survival = 0.5 * (a.stats.lens_survival() + b.stats.lens_survival());
  return out;
}

double luminance(const Rgb& p) { return (double(p.x) + double(p.y) + double(p.z)) / 3.0; }

// Per 8 x 8 block: the mean of the two renders' average, its standard error, and whether any
// pixel of the block received light in either render. The error comes from the per-pixel
// differences between the two independent renders: Var(a_p - b_p) = 2 var_p, so the block
// mean (1 / 2N) sum (a_p + b_p) has variance sum var_p / (2 N^2), estimated by
// sum (a_p - b_p)^2 / (4 N^2) without assuming the pixels of a block are alike.
struct Blocks {
  std::vector<double> mean, std_error;
  std::vector<bool> lit;
};
Blocks block_statistics(const TwoRenders& r) {
  Blocks out;
  constexpr double n = kBlock * kBlock;
  for (int by = 0; by < kBlocksY; ++by)
    for (int bx = 0; bx < kBlocksX; ++bx) {
      double sum = 0, diff2 = 0;
      bool lit = false;
      for (int y = by * kBlock; y < (by + 1) * kBlock; ++y)
        for (int x = bx * kBlock; x < (bx + 1) * kBlock; ++x) {
          const double a = luminance(r.a.at(x, y)), b = luminance(r.b.at(x, y));
          sum += a + b;
          diff2 += (a - b) * (a - b);
          lit = lit || a > 0 || b > 0;
        }
      out.mean.push_back(sum / (2 * n));
      out.std_error.push_back(std::sqrt(diff2) / (2 * n));
      out.lit.push_back(lit);
    }
  return out;
}

struct Config {
  const char* lens;
  double stop_fraction;  // of the fully open stop diameter
  IrisShape iris = {};   // issue 11: the tables are carved for the blades
};

// Per configuration: 24 blocks, |z| < 4 each (two-sided p = 6e-5 per block under the null,
// about 0.5% for the 96 comparisons of this test; the standard errors are estimated from 64
// pixel differences each, close enough to normal at that count). Fixed seeds: reproducible.
// Both modes' renders of the same block must agree on being black: a region visibly lit in
// one mode (block mean above 1e-3 of the image mean; a ring artifact is far brighter) and
// black in the other is the ring artifact. Fainter slivers at the edge of a fisheye's image
// circle are allowed to be missed by the mode with fewer useful samples.
void expect_same_image(const Config& c) {
  SCOPED_TRACE(std::string(c.lens) + " at " + std::to_string(c.stop_fraction) + " of the open stop, " +
               std::to_string(c.iris.blades) + " blades");
  const Scene scene = checker_scene();
  const Accel accel(scene);
  std::string path = std::string("lenses/") + c.lens;
  if (!path.ends_with(".zmx")) path += ".dat";
  LensPrescription rx = load_lens_file(path);
  auto lens = std::make_shared<LensSystem>(std::move(rx), 1.0);
  lens->set_stop_diameter_mm(c.stop_fraction * lens->max_stop_diameter_mm());
  lens->set_iris(c.iris);
  lens->set_film_distance_mm(film_distance_for_focus(*lens, 2.0));
  FilmGeometry film;
  film.width_px = kWidth;
  film.height_px = kHeight;
  const RealisticCamera rear = make_realistic_camera(Mat4::identity(), lens, film, LensSampling::RearElement);
  const RealisticCamera pupil = make_realistic_camera(Mat4::identity(), lens, film, LensSampling::ExitPupil);
  // Rear sampling gets more samples so that both modes have comparable noise.
  const TwoRenders r = render_twice(accel, rear, 64);
  const TwoRenders p = render_twice(accel, pupil, 16);
  EXPECT_GT(p.survival, r.survival);
  const Blocks br = block_statistics(r), bp = block_statistics(p);
  int lit_blocks = 0;
  double var_rear = 0, var_pupil = 0, image_mean = 0;
  for (size_t i = 0; i < br.mean.size(); ++i) image_mean += bp.mean[i] / double(br.mean.size());
  for (size_t i = 0; i < br.mean.size(); ++i) {
    const bool visible = std::max(br.mean[i], bp.mean[i]) > 1e-3 * image_mean;
    EXPECT_TRUE(br.lit[i] == bp.lit[i] || !visible)
        << "block " << i << " is black in one mode only: rear " << br.mean[i] << " pupil " << bp.mean[i];
    if (br.lit[i]) ++lit_blocks;
    const double se = std::hypot(br.std_error[i], bp.std_error[i]);
    EXPECT_LE(std::abs(br.mean[i] - bp.mean[i]), 4 * se + 1e-7)
        << "block " << i << ": rear " << br.mean[i] << " +- " << br.std_error[i] << ", pupil " << bp.mean[i] << " +- "
        << bp.std_error[i];
    var_rear += br.std_error[i] * br.std_error[i];
    var_pupil += bp.std_error[i] * bp.std_error[i];
  }
  EXPECT_GT(lit_blocks, 0);
  // Less noise per sample with the pupil: at a quarter of the samples it is at least as quiet
  // wherever rear sampling wastes most rays (stopped down: rear survival ~20%).
  if (c.stop_fraction < 1) {
    EXPECT_LT(var_pupil, var_rear);
  }
}

TEST(PupilRender, SameImageAsRearSamplingFullyOpen) { expect_same_image({"dgauss", 1.0}); }

TEST(PupilRender, SameImageAsRearSamplingStoppedDown) {
  expect_same_image({"dgauss", 0.5});
  expect_same_image({"wide.22mm", 0.5});
}

TEST(PupilRender, SameImageAsRearSamplingWithAnIris) {
  // Issue 11: exit-pupil tables carved for 5 and 6 blades, turned and curved.
  expect_same_image({"dgauss", 0.5, {.blades = 6, .rotation_deg = 15}});
  expect_same_image({"wide.22mm", 0.6, {.blades = 5, .curvature = 0.4}});
}

TEST(PupilRender, SameImageAsRearSamplingThroughTheFisheye) {
  // The 10 mm fisheye's image circle is smaller than the full-frame film: the corner blocks
  // are black in both modes and the edge of the circle must match.
  expect_same_image({"fisheye.10mm", 1.0});
}

TEST(PupilRender, SameImageAsRearSamplingThroughAnEvenAsphere) {
  // Issue 10: the 50 mm singlet whose rear surface is an even asphere (the Newton search in
  // both the table build and the batch tracer), open and stopped down.
  expect_same_image({"zemax/even_asphere_50mm.zmx", 1.0});
  expect_same_image({"zemax/even_asphere_50mm.zmx", 0.5});
}

}  // namespace
}  // namespace lr
