// Exit-pupil tables of dispersive lenses (issue 9), one set per wavelength band, hold at every
// wavelength: at 400, 550 and 700 nm, rays drawn from the band's tables survive >= 90%
// wherever light passes, and every ray that passes (found by rear-element sampling, traced
// at that wavelength) lies where the tables' pdf is positive (no light left out: unbiased);
// also behind a bladed iris.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "core/rng.h"
#include "core/sampling.h"
#include "lens_files/lens_file.h"
#include "optics/lens_analysis.h"
#include "pupils/exit_pupil.h"

namespace lr {
namespace {

bool passes_at(const LensSystem& lens, Vec2d film, Vec2d rear, double nm) {
  const Vec3d o{film.x, film.y, 0};
  LensRay out;
  return lens.trace_from_film({o, normalize(Vec3d{rear.x, rear.y, lens.rear_z_mm()} - o)}, &out, nullptr, nm).passed();
}

TEST(SpectralExitPupil, BandsAreEqualInInverseSquareWavelength) {
  EXPECT_EQ(pupil_band_edge_nm(0), 380.0);
  EXPECT_EQ(pupil_band_edge_nm(kPupilWavelengthBands), 780.0);
  for (int e = 0; e < kPupilWavelengthBands; ++e) {
    const double a = pupil_band_edge_nm(e), b = pupil_band_edge_nm(e + 1);
    EXPECT_NEAR(1 / (a * a) - 1 / (b * b), (1 / (380.0 * 380.0) - 1 / (780.0 * 780.0)) / kPupilWavelengthBands, 1e-12);
    EXPECT_EQ(pupil_band_of(0.5 * (a + b)), e);
  }
  EXPECT_EQ(pupil_band_of(300), 0);
  EXPECT_EQ(pupil_band_of(900), kPupilWavelengthBands - 1);
}

TEST(SpectralExitPupil, TablesHoldAt400_550And700Nanometres) {
  struct Case {
    const char* file;
    double stop_fraction;
    IrisShape iris{};
  };
  constexpr double half_diagonal_mm = 0.5 * 43.27;
  // A fast double Gauss stopped down (where one table set over 380-780 nm would halve in
  // vain) and a retrofocus wide angle fully open (vignetting at the corners).
  // And the double Gauss half open behind a 6-blade iris (issue 11): the bands' tables are
  // carved by the blades as well.
  for (const Case& c : {Case{"1953-angenieux-double-gauss-us2701982", 0.3}, Case{"1971-nikon-retrofocus-wideangle-us3583791", 1.0},
                        Case{"1953-angenieux-double-gauss-us2701982", 0.5, IrisShape{.blades = 6, .rotation_deg = 15}}}) {
    SCOPED_TRACE(std::string(c.file) + " stop " + std::to_string(c.stop_fraction) + ", " + std::to_string(c.iris.blades) +
                 " blades");
    LensSystem lens(load_lens_file(std::string("lenses/patents/") + c.file + ".dat"), 50);
    ASSERT_TRUE(lens.is_dispersive());
    lens.set_film_distance_mm(film_distance_for_focus(lens, 10.0));
    lens.set_stop_diameter_mm(c.stop_fraction * lens.max_stop_diameter_mm());
    if (c.iris.blades > 0) lens.set_iris(c.iris);
    std::vector<std::unique_ptr<ExitPupilSampler>> bands;
    for (int b = 0; b < kPupilWavelengthBands; ++b)
      bands.push_back(std::make_unique<ExitPupilSampler>(lens, half_diagonal_mm, pupil_band_options(b)));
    if (c.iris.blades == 0) {
      EXPECT_EQ(bands[0]->table_count(), 64);  // no futile halving (see exit_pupil.h)
    }
    Pcg32 rng(11);
    for (double nm : {400.0, 550.0, 700.0}) {
      const ExitPupilSampler& pupil = *bands[size_t(pupil_band_of(nm))];
      int lit_points = 0;
      for (double field : {0.0, 0.3, 0.6, 0.8, 0.95, 1.0}) {
        SCOPED_TRACE(std::to_string(nm) + " nm, field " + std::to_string(field));
        const double phi = 2 * std::numbers::pi * rng.next_double();
        const Vec2d film{field * half_diagonal_mm * std::cos(phi), field * half_diagonal_mm * std::sin(phi)};
        int rear_passed = 0, uncovered = 0;
        const double rear_r = rear_sampling_radius_mm(lens, field * half_diagonal_mm);
        for (int k = 0; k < 8000; ++k) {
          const Vec2d rear = concentric_sample_disk({rng.next_double(), rng.next_double()}) * rear_r;
          if (!passes_at(lens, film, rear, nm)) continue;
          ++rear_passed;
          uncovered += pupil.pdf(film, rear) <= 0;
        }
        EXPECT_EQ(uncovered, 0) << "of " << rear_passed << " passing rays";
        if (rear_passed == 0) continue;
        ++lit_points;
        int drawn = 0, passed = 0;
        for (int k = 0; k < 2000; ++k) {
          const auto s = pupil.sample(film, {rng.next_double(), rng.next_double()});
          if (!s) continue;
          ++drawn;
          passed += passes_at(lens, film, s->point_mm, nm);
        }
        ASSERT_GT(drawn, 0);
        // 2000 draws: standard error below 0.7% at 90%.
        EXPECT_GE(double(passed) / drawn, 0.90);
      }
      EXPECT_GE(lit_points, 4);
    }
  }
}

}  // namespace
}  // namespace lr
