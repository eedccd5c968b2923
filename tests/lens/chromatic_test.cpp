// Dispersion in the lens: a catalogue-glass singlet against the lensmaker's formula with
// n(λ) from SCHOTT's published Sellmeier coefficients (written out here, independent of the
// catalogue reader), the dispersive tracers (scalar exact, batch tabulated) against each
// other, `at_wavelength` at the d line bit for bit the lens without dispersion, and the
// chief-ray search behind the lateral colour.
#include <gtest/gtest.h>

#include <cmath>

#include "core/rng.h"
#include "lens_files/lens_file.h"
#include "lens_files/table_file.h"
#include "lens_tools/chromatic.h"
#include "optics/glass.h"
#include "optics/lens_analysis.h"
#include "optics/lens_system.h"
#include "pupils/exit_pupil.h"

namespace lr {
namespace {

// SCHOTT N-BK7 data sheet: Sellmeier B1..B3, C1..C3 (µm²).
double n_bk7(double nm) {
  const double l2 = (nm * 1e-3) * (nm * 1e-3);
  return std::sqrt(1 + 1.03961212 * l2 / (l2 - 0.00600069867) + 0.231792344 * l2 / (l2 - 0.0200179144) +
                   1.01046945 * l2 / (l2 - 103.560653));
}

const GlassCatalogue& catalogue() {
  static const GlassCatalogue c = GlassCatalogue::load("lenses/glass/catalog.tsv");
  return c;
}

// Biconvex N-BK7 singlet R1 = 50, R2 = -50, 6 mm thick, stop 10 mm behind it.
constexpr double kR1 = 50, kR2 = -50, kThickness = 6;
LensSystem bk7_singlet() {
  LensPrescription p = parse_lens_text("50 6 1.5 20\n-50 10 1 20\n0 0 0 8\n", "singlet.dat");
  const CatalogueGlass& g = *catalogue().find("SCHOTT", "N-BK7");
  p.surfaces[0].glass = g;
  p.surfaces[0].ior = catalogue_glass_index(g, kWavelengthD_nm);
  return LensSystem(p, 40);
}

// Thick lens in air (Hecht §6.2): 1/f = (n-1) (1/R1 - 1/R2 + (n-1) t / (n R1 R2)),
// BFD = f (1 - (n-1) t / (n R1)).
double thick_lens_efl(double n) { return 1 / ((n - 1) * (1 / kR1 - 1 / kR2 + (n - 1) * kThickness / (n * kR1 * kR2))); }
// The lens's last surface is the stop, 10 mm behind the glass: its back focal distance is
// the glass's minus 10 mm.
double thick_lens_bfd(double n) { return thick_lens_efl(n) * (1 - (n - 1) * kThickness / (n * kR1)) - 10; }

TEST(Chromatic, CatalogueSingletFollowsTheLensmakersFormulaAtFDAndC) {
  const LensSystem lens = bk7_singlet();
  EXPECT_TRUE(lens.is_dispersive());
  for (double nm : {kWavelengthF_nm, kWavelengthD_nm, kWavelengthC_nm, 400.0, 700.0}) {
    SCOPED_TRACE(nm);
    const ParaxialProperties p = compute_paraxial_properties(lens.at_wavelength(nm));
    EXPECT_NEAR(p.efl_mm, thick_lens_efl(n_bk7(nm)), 1e-9);
    EXPECT_NEAR(p.bfd_mm, thick_lens_bfd(n_bk7(nm)), 1e-9);
    EXPECT_NEAR(paraxial_film_distance_at(lens, nm, INFINITY), thick_lens_bfd(n_bk7(nm)), 1e-9);
  }
  // Axial colour: the blue F line focuses closer to the lens than the red C line.
  const AxialColor axial = compute_axial_color(lens, INFINITY);
  EXPECT_NEAR(axial.paraxial_mm, thick_lens_bfd(n_bk7(kWavelengthF_nm)) - thick_lens_bfd(n_bk7(kWavelengthC_nm)), 1e-9);
  EXPECT_LT(axial.paraxial_mm, -0.7);  // about -f / Vd = -49.5 / 64 mm
  // The real-ray best focus has the same colour plus a little spherochromatism.
  EXPECT_NEAR(axial.real_mm, axial.paraxial_mm, 0.05 * std::abs(axial.paraxial_mm));
}

TEST(Chromatic, ZemaxCatalogueGlassDispersesWithTheMakersFormula) {
  // The same singlet as a .zmx whose GLAS row names the catalogue glass: the file gives no
  // index, the shipped catalogue's SCHOTT N-BK7 gives n(lambda) for the spectral camera.
  const std::string zmx =
      "MODE SEQ\nUNIT MM X W X CM MR CPMM\nGCAT SCHOTT\n"
      "SURF 0\n  CURV 0\n  DISZ INFINITY\n"
      "SURF 1\n  CURV 0.02\n  DISZ 6\n  GLAS N-BK7\n  DIAM 10\n"
      "SURF 2\n  CURV -0.02\n  DISZ 10\n  DIAM 10\n"
      "SURF 3\n  STOP\n  CURV 0\n  DISZ 40\n  DIAM 4\n"
      "SURF 4\n  CURV 0\n  DISZ 0\n";
  const LensPrescription p = parse_lens_file_bytes(zmx, "singlet.zmx");
  ASSERT_TRUE(p.surfaces[0].glass.has_value());
  EXPECT_EQ(p.surfaces[0].glass_name, "N-BK7");
  const LensSystem lens(p, 40);
  EXPECT_TRUE(lens.is_dispersive());
  for (double nm : {kWavelengthF_nm, kWavelengthD_nm, kWavelengthC_nm, 400.0, 700.0}) {
    SCOPED_TRACE(nm);
    EXPECT_NEAR(lens.at_wavelength(nm).surfaces()[0].ior_behind, n_bk7(nm), 1e-9);
    EXPECT_NEAR(compute_paraxial_properties(lens.at_wavelength(nm)).efl_mm, thick_lens_efl(n_bk7(nm)), 1e-9);
  }
}

TEST(Chromatic, AtTheDLineTheLensTracesBitForBitAsWithoutDispersion) {
  // A patent lens with Vd on every glass row, and the same rows without Vd.
  const LensPrescription with_vd = load_lens_file("lenses/patents/1953-angenieux-double-gauss-us2701982.dat");
  LensPrescription without_vd = with_vd;
  for (LensSurfaceSpec& s : without_vd.surfaces) s.abbe_number.reset();
  const LensSystem dispersive(with_vd, 56), plain(without_vd, 56);
  ASSERT_TRUE(dispersive.is_dispersive());
  ASSERT_FALSE(plain.is_dispersive());
  const LensSystem off = dispersive.at_wavelength(kWavelengthD_nm);
  EXPECT_FALSE(off.is_dispersive());
  Pcg32 rng(3);
  LensRayBatch a, b, c;
  a.count = b.count = c.count = LensRayBatch::kCapacity;
  for (int i = 0; i < a.count; ++i) {
    const Vec3d o{4 * rng.next_double(), 0, 0};
    const LensRay r{o, normalize(Vec3d{20 * rng.next_double() - 10, 20 * rng.next_double() - 10, 56} - o)};
    a.set(i, r), b.set(i, r), c.set(i, r);
    c.wavelength_nm[i] = kWavelengthD_nm;
    LensRay out_plain, out_dispersive;
    const TraceOutcome t0 = plain.trace_from_film(r, &out_plain);
    const TraceOutcome t1 = dispersive.trace_from_film(r, &out_dispersive, nullptr, kWavelengthD_nm);
    EXPECT_EQ(t0.fate, t1.fate);
    if (t0.passed()) {
      EXPECT_TRUE(out_plain.direction == out_dispersive.direction && out_plain.origin == out_dispersive.origin);
    }
  }
  c.spectral = false;  // the d-line path of a dispersive lens
  plain.trace_from_film_batch(a);
  off.trace_from_film_batch(b);
  dispersive.trace_from_film_batch(c);
  for (int i = 0; i < a.count; ++i) {
    EXPECT_EQ(a.fate[i], b.fate[i]);
    EXPECT_EQ(a.fate[i], c.fate[i]);
    EXPECT_TRUE(a.ray(i).direction == b.ray(i).direction && a.ray(i).direction == c.ray(i).direction);
  }
}

TEST(Chromatic, SpectralBatchAgreesWithTheExactScalarTrace) {
  const LensSystem lens(load_lens_file("lenses/patents/1953-angenieux-double-gauss-us2701982.dat"), 56);
  Pcg32 rng(5);
  LensRayBatch batch;
  batch.count = LensRayBatch::kCapacity;
  batch.spectral = true;
  LensRay in[LensRayBatch::kCapacity];
  for (int i = 0; i < batch.count; ++i) {
    const Vec3d o{10 * rng.next_double(), 0, 0};
    in[i] = {o, normalize(Vec3d{16 * rng.next_double() - 8, 16 * rng.next_double() - 8, 56} - o)};
    batch.set(i, in[i]);
    batch.wavelength_nm[i] = 380 + 400 * rng.next_double();
  }
  lens.trace_from_film_batch(batch);
  int passed = 0, differ = 0;
  for (int i = 0; i < batch.count; ++i) {
    LensRay out;
    const TraceOutcome t = lens.trace_from_film(in[i], &out, nullptr, batch.wavelength_nm[i]);
    EXPECT_EQ(t.fate, batch.fate[i]);
    if (!t.passed()) continue;
    ++passed;
    const LensRay b = batch.ray(i);
    // Index tables within 1e-8 of the formula: directions agree to ~1e-8.
    EXPECT_NEAR(b.direction.x, out.direction.x, 1e-7);
    EXPECT_NEAR(b.direction.y, out.direction.y, 1e-7);
    EXPECT_NEAR(b.origin.x, out.origin.x, 1e-6);
    // ...and they do see the wavelength: a ray at the d line goes elsewhere.
    LensRay at_d;
    if (lens.trace_from_film(in[i], &at_d).passed() && std::abs(at_d.direction.x - out.direction.x) > 1e-5) ++differ;
  }
  EXPECT_GT(passed, 20);
  EXPECT_GT(differ, passed / 2);
}

TEST(Chromatic, ChiefRayAtAWavelengthLeavesTowardTheDLineObjectPoint) {
  const LensSystem lens(load_lens_file("lenses/patents/1953-angenieux-double-gauss-us2701982.dat"), 56);
  const double h = 15;
  const auto hf = chief_ray_film_height_mm(lens, h, kWavelengthF_nm, INFINITY);
  const auto hc = chief_ray_film_height_mm(lens, h, kWavelengthC_nm, INFINITY);
  ASSERT_TRUE(hf && hc);
  EXPECT_EQ(*chief_ray_film_height_mm(lens, h, kWavelengthD_nm, INFINITY), h);
  // The F chief ray traced by the dispersive tracer itself (exact n(λ)) leaves parallel to
  // the d-line chief ray.
  auto exit_slope = [&](double film_h, double nm) {
    const LensSystem at = lens.at_wavelength(nm);
    const double x = *find_chief_ray_rear_x_mm(at, film_h);
    const Vec3d o{film_h, 0, 0};
    LensRay out;
    EXPECT_TRUE(lens.trace_from_film({o, normalize(Vec3d{x, 0, lens.rear_z_mm()} - o)}, &out, nullptr, nm).passed());
    return out.direction.x / out.direction.z;
  };
  EXPECT_NEAR(exit_slope(*hf, kWavelengthF_nm), exit_slope(h, kWavelengthD_nm), 1e-10);
  EXPECT_NEAR(exit_slope(*hc, kWavelengthC_nm), exit_slope(h, kWavelengthD_nm), 1e-10);
  EXPECT_GT(std::abs(*hf - *hc), 1e-4);  // a real lens has some lateral colour at 15 mm
  const std::vector<LateralColor> lateral = compute_lateral_color(lens, 21.6, std::vector<double>{0.7}, INFINITY);
  ASSERT_TRUE(lateral[0].f_minus_c_mm);
}

TEST(Chromatic, LensWithoutDispersionHasNoColour) {
  const LensSystem lens(load_lens_file("lenses/dgauss.dat"), 36.1);
  EXPECT_FALSE(lens.is_dispersive());
  const AxialColor a = compute_axial_color(lens, INFINITY);
  EXPECT_EQ(a.paraxial_mm, 0);
  EXPECT_EQ(a.real_mm, 0);
  EXPECT_EQ(*chief_ray_film_height_mm(lens, 10, kWavelengthF_nm, INFINITY), 10);
}

}  // namespace
}  // namespace lr
