// Lens prescription reader: the three formats, the byte-level traps of real files, and
// every rejected input with its exact message (lenses/FORMAT.md).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "core/error.h"
#include "lens_files/lens_file.h"
#include "lens_files/table_file.h"
#include "optics/lens_analysis.h"
#include "optics/shipped_data.h"

namespace lr {
namespace {

namespace fs = std::filesystem;

// The 50 mm double Gauss as printed in pbrt's dgauss.50mm.dat (thickness after each surface).
const char* const kDgaussPbrt =
    "# D-GAUSS F/2 22deg HFOV\t\t\t\r\n"
    "# US patent 2,673,491 Tronnier\"\t\t\t\r\n"
    "#    radius\t axpos\tN\taperture\r\n"
    "29.475\t3.76\t1.67\t25.2\r\n"
    "84.83\t0.12\t1\t25.2\r\n"
    "19.275\t4.025\t1.67\t23\r\n"
    "40.77\t3.275\t1.699\t23\r\n"
    "12.75\t5.705\t1\t18\r\n"
    "0\t4.5\t0\t17.1\r\n"
    "-14.495\t1.18\t1.603\t17\r\n"
    "40.77\t6.065\t1.658\t20\r\n"
    "-20.385\t0.19\t1\t20\r\n"
    "437.065\t3.22\t1.717\t20\r\n"
    "-39.73\t0\t1\t20\r\n";

std::string message_of(const std::string& text, LensFileFormat format = LensFileFormat::Auto) {
  try {
    parse_lens_text(text, "t.dat", format);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(LensFile, ReadsPbrtWithCrlfTabsAndQuotesInComments) {
  const LensPrescription p = parse_lens_text(kDgaussPbrt, "lenses/dgauss.50mm.dat");
  EXPECT_EQ(p.format, LensFileFormat::Pbrt);
  EXPECT_EQ(p.name, "dgauss.50mm");
  ASSERT_EQ(p.surfaces.size(), 11u);
  EXPECT_EQ(p.stop_index, 5);
  EXPECT_TRUE(p.surfaces[5].is_stop);
  EXPECT_DOUBLE_EQ(p.surfaces[0].radius_mm, 29.475);
  EXPECT_DOUBLE_EQ(p.surfaces[0].thickness_mm, 3.76);
  EXPECT_DOUBLE_EQ(p.surfaces[0].ior, 1.67);
  EXPECT_DOUBLE_EQ(p.surfaces[10].aperture_diameter_mm, 20);
  EXPECT_EQ(p.surfaces[0].source_line, 4);
  ASSERT_EQ(p.comments.size(), 3u);
  EXPECT_EQ(p.comments[1], " US patent 2,673,491 Tronnier\"");
  EXPECT_FALSE(p.nominal_focal_length_mm);
}

TEST(LensFile, ReadsTheLastNumberWithoutAFinalNewline) {
  const LensPrescription p = parse_lens_text("10 2 1.5 8\n0 3 0 6\n-10 0 1 8.25", "t.dat");
  ASSERT_EQ(p.surfaces.size(), 3u);
  EXPECT_DOUBLE_EQ(p.surfaces[2].aperture_diameter_mm, 8.25);
}

TEST(LensFile, ConvertsKolbAxposPositionsToThicknesses) {
  // Kolb's column 2 is the distance from the previous surface: thickness[i] = axpos[i+1].
  const LensPrescription p = parse_lens_text(
      "# radius axpos N aperture\n  58.950\t0.000\t1.670\t50.4\n 0\t\t7.5\t0\t30\n -40.77\t6.0\t1.0\t\t40.0", "t.dat");
  EXPECT_EQ(p.format, LensFileFormat::Axpos);
  ASSERT_EQ(p.surfaces.size(), 3u);
  EXPECT_DOUBLE_EQ(p.surfaces[0].thickness_mm, 7.5);
  EXPECT_DOUBLE_EQ(p.surfaces[1].thickness_mm, 6.0);
  EXPECT_DOUBLE_EQ(p.surfaces[2].thickness_mm, 0.0);
  EXPECT_EQ(p.stop_index, 1);
}

TEST(LensFile, ReadsIsetLeadingFocalLengthAndStopWithIndexOne) {
  const LensPrescription p =
      parse_lens_text("# Focal length (mm)\n50.000\n# radius axpos N aperture\n20 3 1.6 16\n0 2 1.000 10\n-20 0 1 16\n", "t.dat");
  EXPECT_EQ(p.format, LensFileFormat::Iset);
  ASSERT_TRUE(p.nominal_focal_length_mm);
  EXPECT_DOUBLE_EQ(*p.nominal_focal_length_mm, 50);
  ASSERT_EQ(p.surfaces.size(), 3u);
  EXPECT_EQ(p.stop_index, 1);
  EXPECT_DOUBLE_EQ(p.surfaces[1].ior, 1.0);
}

TEST(LensFile, KeepsTheOptionalAbbeNumber) {
  const LensPrescription p = parse_lens_text("20 3 1.6 16 58.5\n0 2 0 10\n-20 0 1 16\n", "t.dat");
  ASSERT_TRUE(p.surfaces[0].abbe_number);
  EXPECT_DOUBLE_EQ(*p.surfaces[0].abbe_number, 58.5);
  EXPECT_FALSE(p.surfaces[1].abbe_number);
}

TEST(LensFile, IsetTrailingFlatRowIsAnImagePlaneMarker) {
  // reversed.telephoto.37deg: no stop row; the last flat row, wider than every glass
  // surface, sits at the image distance. It is dropped, the image distance stays as the
  // last thickness (not track), and the rim that limits the axial beam becomes the stop.
  const char* text =
      "100\n"
      "40 8 1.6 30\n"   // marginal ray from infinity, y-nu: y = 1, semi-aperture / y = 15
      "-40 10 1 30\n"   // y = 0.925: 16.2
      "-20 3 1.6 8\n"   // y = 0.636: 6.3, the smallest: this rim is the stop
      "-30 50 1 12\n"   // y = 0.618: 9.7
      "0 0.011 1 160";
  const LensPrescription p = parse_lens_text(text, "t.dat");
  ASSERT_EQ(p.surfaces.size(), 4u);
  EXPECT_DOUBLE_EQ(p.surfaces.back().thickness_mm, 50);
  EXPECT_EQ(p.stop_index, 2);
  EXPECT_TRUE(p.surfaces[2].is_stop);
  LensSystem lens(p, 40);
  EXPECT_DOUBLE_EQ(lens.total_track_mm(), 21);
}

TEST(LensFile, TrimsRimsOfPublishedElementsThatMeetAtTheEdge) {
  // Air gap 3.2 between R = 20 (aperture 30) and R = 40 (aperture 30): the caps meet at
  // h0 where 3.2 + sag(40, h) - sag(20, h) = 0, in the outer 10% of the 15 mm semi-aperture.
  const LensPrescription p = parse_lens_text("0 2 0 10\n60 4 1.5 30\n20 3.2 1 30\n40 6 1.5 30\n-60 0 1 30\n", "t.dat");
  auto sag = [](double r, double h) { return r - std::sqrt(r * r - h * h); };
  const double h0 = 0.5 * p.surfaces[2].aperture_diameter_mm;
  EXPECT_LT(h0, 15);
  EXPECT_GT(h0, 13.5);
  EXPECT_NEAR(3.2 + sag(40, h0) - sag(20, h0), 0, 2e-9);
  EXPECT_DOUBLE_EQ(p.surfaces[3].aperture_diameter_mm, 2 * h0);
}

// ---- every rejected input, with its exact message ----

TEST(LensFile, RejectsNonNumericText) {
  EXPECT_EQ(message_of("20 3 1.6 16\n0 2 abc 10\n-20 0 1 16\n"), "t.dat:2:5: expected a number, found 'abc'");
  EXPECT_EQ(message_of("20 3 1.6 16mm\n0 2 0 10\n-20 0 1 16\n"), "t.dat:1:10: expected a number, found '16mm'");
  EXPECT_EQ(message_of("20 3 1.6 inf\n0 2 0 10\n-20 0 1 16\n"), "t.dat:1:10: expected a finite number, found 'inf'");
}

TEST(LensFile, RejectsRowWithThreeValues) {
  EXPECT_EQ(message_of("20 3 1.6 16\n0 2 0\n-20 0 1 16\n"),
            "t.dat:2:1: expected 4 numbers per row (radius, thickness, index, aperture diameter) and an optional Abbe "
            "number, found 3");
}

TEST(LensFile, RejectsRowWithSixValues) {
  EXPECT_EQ(message_of("20 3 1.6 16 60 7\n0 2 0 10\n-20 0 1 16\n"),
            "t.dat:1:16: expected 4 numbers per row (radius, thickness, index, aperture diameter) and an optional Abbe "
            "number, found 6");
}

TEST(LensFile, RejectsZeroOrNegativeAperture) {
  EXPECT_EQ(message_of("20 3 1.6 16\n0 2 0 0\n-20 0 1 16\n"), "t.dat:2:7: aperture diameter must be positive, found 0");
  EXPECT_EQ(message_of("20 3 1.6 -16\n0 2 0 10\n-20 0 1 16\n"), "t.dat:1:10: aperture diameter must be positive, found -16");
}

TEST(LensFile, RejectsApertureLargerThanTheSphere) {
  EXPECT_EQ(message_of("20 3 1.6 16\n0 2 0 10\n-5 0 1 10.5\n"),
            "t.dat:3:8: aperture diameter 10.5 is larger than the sphere allows (2|R| = 10)");
}

TEST(LensFile, RejectsNegativeThickness) {
  EXPECT_EQ(message_of("20 3 1.6 16\n0 -2 0 10\n-20 0 1 16\n"), "t.dat:2:3: negative thickness -2");
  // axpos: the thickness after row 1 is row 2's position, so row 2 is named.
  EXPECT_EQ(message_of("20 0 1.6 16\n0 3 0 10\n-20 -2 1 16\n"), "t.dat:3:5: negative thickness -2");
}

TEST(LensFile, RejectsIndexBelowOneOnGlassRows) {
  EXPECT_EQ(message_of("20 3 0.9 16\n0 2 0 10\n-20 0 1 16\n"),
            "t.dat:1:6: refractive index must be at least 1 on a glass surface, found 0.9");
  EXPECT_EQ(message_of("20 3 0 16\n0 2 0 10\n-20 0 1 16\n"),
            "t.dat:1:6: refractive index must be at least 1 on a glass surface, found 0");
}

TEST(LensFile, RejectsStopThatIsNotInAir) {
  EXPECT_EQ(message_of("20 3 1.6 16\n0 2 1.5 10\n-20 0 1 16\n"),
            "t.dat:2:5: the aperture stop (radius 0) must be in air, index 0 or 1, found 1.5");
}

TEST(LensFile, RejectsFileWithoutStop) {
  EXPECT_EQ(message_of("20 4 1.6 16\n-20 0 1 16\n"), "t.dat: no aperture stop (a row with radius 0)");
  // In ISET files too, unless the last flat row is an image-plane marker.
  EXPECT_EQ(message_of("50\n20 4 1.6 16\n-20 0 1 16\n"), "t.dat: no aperture stop (a row with radius 0)");
}

TEST(LensFile, RejectsTwoStops) {
  EXPECT_EQ(message_of("20 3 1.6 16\n0 2 0 10\n0 2 0 10\n-20 0 1 16\n"),
            "t.dat:3:1: second aperture stop (radius 0); the first is on line 2");
}

TEST(LensFile, RejectsElementsThatIntersect) {
  // R = 10 then R = -10, 1 mm apart: the caps meet where 2 (10 - sqrt(100 - h^2)) = 1,
  // h = sqrt(9.75) = 3.122 mm, well inside the 4.5 mm semi-apertures.
  EXPECT_EQ(message_of("0 2 0 8\n-10 3 1.5 9\n10 1 1 9\n-10 3 1.5 9\n50 0 1 9\n"),
            "t.dat:4:1: this surface crosses the surface on line 3 at height 3.122 mm, inside the clear "
            "semi-aperture of 4.5 mm; the elements intersect");
}

TEST(LensFile, RejectsEmptyFile) {
  EXPECT_EQ(message_of(""), "t.dat: no lens surfaces (the file is empty or holds only comments)");
  EXPECT_EQ(message_of("# only a comment\r\n\r\n"), "t.dat: no lens surfaces (the file is empty or holds only comments)");
}

TEST(LensFile, ReadsATableWithoutZeroThicknessAsPbrtWithAnImageDistance) {
  // Axpos tables start with 0, so this one is pbrt; its last thickness is the image distance.
  const LensPrescription p = parse_lens_text("20 3 1.6 16 60\n0 2 1 10\n-20 5 1 16\n", "t.dat");
  EXPECT_EQ(p.format, LensFileFormat::Pbrt);
  EXPECT_DOUBLE_EQ(p.surfaces[2].thickness_mm, 5);
  EXPECT_EQ(*p.surfaces[0].abbe_number, 60);
}

TEST(LensFile, RejectsAmbiguousFormat) {
  EXPECT_EQ(message_of("20 0 1.6 16\n0 2 0 10\n-20 0 1 16\n"),
            "t.dat:1:4: cannot tell the format: the first and the last row both have thickness 0 (pbrt files end "
            "with 0, Kolb axpos files start with 0); name it with --lens-format");
}

TEST(LensFile, RejectsFilmSideGlass) {
  EXPECT_EQ(message_of("20 3 1.6 16\n0 2 0 10\n-20 0 1.5 16\n"),
            "t.dat:3:7: the medium behind the last surface (toward the film) must be air, index 1, found 1.5");
}

// ---- shipped lenses and the reference files ----

std::vector<fs::path> dat_files_under(const fs::path& dir) {
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file() && e.path().extension() == ".dat") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

TEST(LensFile, LoadsEveryShippedLens) {
  const std::vector<fs::path> files = dat_files_under("lenses");
  EXPECT_EQ(files.size(), 35u);  // 7 at the top, 4 in kolb/, 9 in iset/, 15 in patents/
  for (const fs::path& f : files) {
    SCOPED_TRACE(f.string());
    const LensPrescription p = load_lens_file(f.string());
    EXPECT_GE(p.stop_index, 0);
    const LensSystem lens(p, 10);
    EXPECT_GT(compute_paraxial_properties(lens).efl_mm, 0);
  }
}

TEST(LensFile, LoadsEveryReferenceFile) {
  const fs::path dir = "../shared/reference-lenses";
  if (!fs::is_directory(dir)) GTEST_SKIP() << "no ../shared/reference-lenses beside the repository";
  const std::vector<fs::path> files = dat_files_under(dir);
  EXPECT_EQ(files.size(), 17u);
  for (const fs::path& f : files) {
    SCOPED_TRACE(f.string());
    const LensSystem lens(load_lens_file(f.string()), 10);
    EXPECT_GT(compute_paraxial_properties(lens).efl_mm, 0);
  }
}

TEST(LensFile, ShippedLensesHaveTheReferenceFocalLengths) {
  // Paraxial EFL / BFD from ../shared/reference-lenses/README.md (an independent y-nu trace).
  struct Expect {
    const char* file;
    double efl, bfd;
  };
  for (const Expect& e : {Expect{"lenses/dgauss.dat", 50.358, 36.106}, Expect{"lenses/dgauss.50mm.dat", 50.358, 36.106},
                          Expect{"lenses/wide.22mm.dat", 22.023, 14.318}, Expect{"lenses/telephoto.250mm.dat", 249.567, 105.070},
                          Expect{"lenses/fisheye.10mm.dat", 9.991, 23.161}, Expect{"lenses/kolb/dgauss.dat", 100.716, 72.212},
                          Expect{"lenses/kolb/wide.dat", 100.107, 65.083}, Expect{"lenses/kolb/telephoto.dat", 99.827, 42.028},
                          Expect{"lenses/kolb/fisheye.dat", 99.914, 231.605},
                          Expect{"lenses/iset/reversed.telephoto.42deg.100mm.dat", 100.220, 157.872}}) {
    SCOPED_TRACE(e.file);
    const ParaxialProperties p = compute_paraxial_properties(LensSystem(load_lens_file(e.file), 10));
    EXPECT_NEAR(p.efl_mm, e.efl, 6e-4);
    EXPECT_NEAR(p.bfd_mm, e.bfd, 6e-4);
  }
  for (const auto& [file, efl] : {std::pair{"lenses/iset/tessar.22deg.50.0mm.dat", 50.090},
                                  std::pair{"lenses/iset/wide.40deg.50.0mm.dat", 51.158},
                                  std::pair{"lenses/iset/wide.56deg.50.0mm.dat", 49.751},
                                  std::pair{"lenses/iset/fisheye.87deg.50.0mm.dat", 50.080},
                                  std::pair{"lenses/iset/petzval.12deg.50.0mm.dat", 49.923}}) {
    SCOPED_TRACE(file);
    EXPECT_NEAR(compute_paraxial_properties(LensSystem(load_lens_file(file), 10)).efl_mm, efl, 6e-4);
  }
}

TEST(LensFile, ScaledLensesHaveExactlyTheNominalFocalLength) {
  EXPECT_NEAR(compute_paraxial_properties(LensSystem(load_lens_file("lenses/fisheye.16mm.dat"), 10)).efl_mm, 16.0, 1e-8);
  EXPECT_NEAR(compute_paraxial_properties(LensSystem(load_lens_file("lenses/wide.35mm.dat"), 10)).efl_mm, 35.0, 1e-8);
}

TEST(LensFile, ShippedFilesMatchTheReferenceData) {
  const fs::path dir = "../shared/reference-lenses";
  if (!fs::is_directory(dir)) GTEST_SKIP() << "no ../shared/reference-lenses beside the repository";
  for (const auto& [shipped, reference] : {std::pair{"lenses/dgauss.dat", "dgauss.50mm.dat"},
                                           std::pair{"lenses/kolb/fisheye.dat", "fisheye.dat"},
                                           std::pair{"lenses/iset/reversed.telephoto.37deg.100mm.dat",
                                                     "iset/reversed.telephoto.37deg.100mm.dat"}}) {
    SCOPED_TRACE(shipped);
    const LensPrescription a = load_lens_file(shipped), b = load_lens_file((dir / reference).string());
    ASSERT_EQ(a.surfaces.size(), b.surfaces.size());
    for (size_t i = 0; i < a.surfaces.size(); ++i) {
      EXPECT_EQ(a.surfaces[i].radius_mm, b.surfaces[i].radius_mm);
      EXPECT_EQ(a.surfaces[i].thickness_mm, b.surfaces[i].thickness_mm);
      EXPECT_EQ(a.surfaces[i].ior, b.surfaces[i].ior);
      EXPECT_EQ(a.surfaces[i].aperture_diameter_mm, b.surfaces[i].aperture_diameter_mm);
    }
  }
}

TEST(LensFile, ResolvesShippedLensesByName) {
  const fs::path top = fs::weakly_canonical("lenses");
  ::setenv("LENSRENDER_LENS_DIR", top.c_str(), 1);
  EXPECT_EQ(fs::path(resolve_lens_path("dgauss")), top / "dgauss.dat");
  EXPECT_EQ(fs::path(resolve_lens_path("dgauss.dat")), top / "dgauss.dat");
  EXPECT_EQ(fs::path(resolve_lens_path("dgauss.50mm")), top / "dgauss.50mm.dat");
  EXPECT_EQ(fs::path(resolve_lens_path("tessar.22deg.50.0mm")), top / "iset" / "tessar.22deg.50.0mm.dat");
  EXPECT_EQ(resolve_lens_path("lenses/wide.22mm.dat"), "lenses/wide.22mm.dat");  // an existing path as is
  try {
    resolve_lens_path("nosuchlens");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "--lens: no lens file 'nosuchlens' and no shipped lens of that name in " +
                                         top.string() + " (`lensrender lens list` shows them)");
  }
  ::unsetenv("LENSRENDER_LENS_DIR");
  // Without the variable the folder is found from the executable or the source tree.
  EXPECT_EQ(fs::weakly_canonical(shipped_lens_directory()), top);
}

}  // namespace
}  // namespace lr
