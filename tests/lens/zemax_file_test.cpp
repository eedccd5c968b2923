// Zemax .zmx reading (zemax_file.h): conventions against the same lens as a pbrt table,
// encodings, units, the aperture definitions, first-order data of the shipped files against
// their sources and an independent paraxial trace, every refused construct's message, and
// the public files of ../shared/zemax (skipped when ../shared is not there).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <optional>
#include <sstream>

#include "core/error.h"
#include "lens_files/lens_file.h"
#include "lens_files/lens_json.h"
#include "lens_files/table_file.h"
#include "lens_files/zemax_file.h"
#include "optics/lens_analysis.h"
#include "optics/lens_system.h"

namespace lr {
namespace {

namespace fs = std::filesystem;

GlassIndex no_catalogue(std::string_view name, std::span<const std::string>, const FileLoc& where) {
  throw InputError(where, "test: no catalogue glass " + std::string(name));
}

LensPrescription parse(const std::string& text, const std::string& path = "test.zmx") {
  return parse_zemax_text(text, path, no_catalogue);
}

// Expects parsing to fail with exactly `message` (path:line: ...).
void expect_error(const std::string& text, const std::string& message) {
  try {
    parse(text);
    ADD_FAILURE() << "no error; expected: " << message;
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), message);
  }
}

// A Cooke-type triplet whose radii are exact reciprocals in binary (1 / (1 / R) == R), so the
// .zmx (curvatures) and the pbrt table (radii) describe bit-identical surfaces.
const char* kTripletPbrt =
    "# radius thickness index aperture\n"
    "32 4 1.62 24\n"
    "-512 3 1 24\n"
    "-25 1.5 1.65 18\n"
    "20 2 1 16\n"
    "0 2.5 0 14\n"
    "64 3.5 1.69 18\n"
    "-32 0 1 18\n";

std::string triplet_zmx(const std::string& eol = "\n") {
  const char* lines[] = {
      "VERS 190513 80 123457",
      "MODE SEQ",
      "NAME Test triplet",
      "UNIT MM X W X CM MR CPMM",
      "FLOA",
      "GCAT SCHOTT",
      "SURF 0",
      "  TYPE STANDARD",
      "  CURV 0.0 0 0 0 0 \"\"",
      "  DISZ INFINITY",
      "SURF 1",
      "  TYPE STANDARD",
      "  CURV 0.03125 0 0 0 0 \"\"",
      "  COAT THORC",
      "  DISZ 4",
      "  GLAS ___BLANK 1 0 1.62 60",
      "  DIAM 12 1 0 0 1 \"\"",
      "SURF 2",
      "  CURV -0.001953125",
      "  DISZ 3",
      "  DIAM 12",
      "SURF 3",
      "  CURV -0.04",
      "  DISZ 1.5",
      "  GLAS ___BLANK 1 0 1.65 33",
      "  DIAM 9",
      "SURF 4",
      "  CURV 0.05",
      "  DISZ 2",
      "  DIAM 8",
      "SURF 5",
      "  STOP",
      "  CURV 0",
      "  DISZ 2.5",
      "  DIAM 7",
      "SURF 6",
      "  CURV 0.015625",
      "  DISZ 3.5",
      "  GLAS ___BLANK 1 0 1.69 55",
      "  DIAM 9",
      "SURF 7",
      "  CURV -0.03125",
      "  DISZ 40",
      "  DIAM 9",
      "SURF 8",
      "  CURV 0",
      "  DISZ 0",
  };
  std::string out;
  for (const char* l : lines) out += std::string(l) + eol;
  return out;
}

TEST(ZemaxFile, SphericalLensTracesExactlyAsTheSamePbrtTable) {
  const LensPrescription pbrt = parse_lens_text(kTripletPbrt, "triplet.dat");
  const LensPrescription zmx = parse(triplet_zmx());
  ASSERT_EQ(zmx.surfaces.size(), pbrt.surfaces.size());
  EXPECT_EQ(zmx.stop_index, pbrt.stop_index);
  for (size_t i = 0; i < zmx.surfaces.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(zmx.surfaces[i].radius_mm, pbrt.surfaces[i].radius_mm);
    EXPECT_EQ(zmx.surfaces[i].ior == 0 ? 1.0 : zmx.surfaces[i].ior, pbrt.surfaces[i].ior == 0 ? 1.0 : pbrt.surfaces[i].ior);
    EXPECT_EQ(zmx.surfaces[i].aperture_diameter_mm, pbrt.surfaces[i].aperture_diameter_mm);
    if (i + 1 < zmx.surfaces.size()) {
      EXPECT_EQ(zmx.surfaces[i].thickness_mm, pbrt.surfaces[i].thickness_mm);
    }
  }
  EXPECT_EQ(zmx.surfaces.back().thickness_mm, 40);  // the image distance, kept
  const LensSystem a(pbrt, 40), b(zmx, 40);
  for (int i = 0; i < 200; ++i) {
    const double x = 0.1 * (i % 20) - 1, y = 0.05 * (i / 20);
    const LensRay ray{{x, y, 0}, normalize(Vec3d{0.01 * (i % 7) - x * 0.02, 0.003 * (i % 5), 1})};
    LensRay out_a, out_b;
    const TraceOutcome oa = a.trace_from_film(ray, &out_a), ob = b.trace_from_film(ray, &out_b);
    ASSERT_EQ(oa.fate, ob.fate);
    ASSERT_EQ(oa.surface, ob.surface);
    if (!oa.passed()) continue;
    EXPECT_EQ(out_a.origin.x, out_b.origin.x);
    EXPECT_EQ(out_a.direction.x, out_b.direction.x);
    EXPECT_EQ(out_a.direction.z, out_b.direction.z);
  }
}

std::string utf16le_with_bom(const std::string& ascii) {
  std::string out = "\xFF\xFE";
  for (char c : ascii) out += c, out += '\0';
  return out;
}

TEST(ZemaxFile, Utf16CrlfAndLatin1FilesReadAsTheAsciiFile) {
  const LensPrescription ascii = parse(triplet_zmx());
  const LensPrescription utf16 = parse(decode_lens_file_text(utf16le_with_bom(triplet_zmx("\r\n"))));
  ASSERT_EQ(utf16.surfaces.size(), ascii.surfaces.size());
  for (size_t i = 0; i < ascii.surfaces.size(); ++i) EXPECT_EQ(utf16.surfaces[i].radius_mm, ascii.surfaces[i].radius_mm);
  // ISO-8859-1: the 0xD8 of "Ø" becomes UTF-8; the NAME is kept.
  std::string latin1 = triplet_zmx();
  latin1.replace(latin1.find("NAME Test triplet"), 17, "NAME \xD8" "18 mm");
  const std::string decoded = decode_lens_file_text(latin1);
  EXPECT_NE(decoded.find("NAME \xC3\x98" "18 mm"), std::string::npos);
  EXPECT_EQ(parse(decoded).surfaces.size(), ascii.surfaces.size());
  // UTF-8 with a BOM.
  EXPECT_EQ(decode_lens_file_text("\xEF\xBB\xBF" + triplet_zmx()), triplet_zmx());
}

TEST(ZemaxFile, InchCentimetreAndMetreUnitsScaleToMillimetres) {
  const ParaxialProperties mm = compute_paraxial_properties(LensSystem(parse(triplet_zmx()), 40));
  for (const auto& [unit, scale] : {std::pair{"IN", 25.4}, {"CM", 10.0}, {"M", 1000.0}}) {
    SCOPED_TRACE(unit);
    // The same lens written in the other unit: every length divided by the scale.
    std::string text = triplet_zmx();
    text.replace(text.find("UNIT MM"), 7, std::string("UNIT ") + unit);
    std::istringstream in(text);
    std::string line, out;
    while (std::getline(in, line)) {
      std::istringstream words(line);
      std::string key;
      words >> key;
      double v;
      if ((key == "CURV" || key == "DISZ" || key == "DIAM") && (words >> v)) {
        std::ostringstream s;
        s.precision(17);
        s << "  " << key << " " << (key == "CURV" ? v * scale : v / scale);
        line = s.str();
      }
      out += line + "\n";
    }
    const LensPrescription p = parse(out);
    const ParaxialProperties q = compute_paraxial_properties(LensSystem(p, 40));
    EXPECT_NEAR(q.efl_mm, mm.efl_mm, 1e-9 * mm.efl_mm);
    EXPECT_NEAR(q.bfd_mm, mm.bfd_mm, 1e-9 * mm.efl_mm);
  }
}

TEST(ZemaxFile, EntrancePupilAndFNumberSizeTheStop) {
  // ENPD: the paraxial entrance pupil comes out at the given diameter; FNUM: EFL / EPD.
  std::string enpd = triplet_zmx();
  enpd.replace(enpd.find("FLOA"), 4, "ENPD 8");
  const LensSystem a(parse(enpd), 40);
  EXPECT_NEAR(compute_paraxial_properties(a).entrance_pupil_diameter_mm, 8, 1e-9);
  std::string fnum = triplet_zmx();
  fnum.replace(fnum.find("FLOA"), 4, "FNUM 4.5 0");
  const ParaxialProperties p = compute_paraxial_properties(LensSystem(parse(fnum), 40));
  EXPECT_NEAR(p.f_number, 4.5, 1e-9);
  // FLOA: the stop's DIAM is its semi-diameter.
  EXPECT_EQ(parse(triplet_zmx()).surfaces[4].aperture_diameter_mm, 14);
}

TEST(ZemaxFile, UnknownHarmlessKeywordsAreSkippedAndListed) {
  const LensPrescription p = parse(triplet_zmx());
  ASSERT_FALSE(p.skipped.empty());
  EXPECT_EQ(p.skipped[0], "line 1: VERS");
  EXPECT_NE(std::find(p.skipped.begin(), p.skipped.end(), "line 14: COAT"), p.skipped.end());
}

std::string with_line(const std::string& after, const std::string& insert) {
  std::string text = triplet_zmx();
  const size_t at = text.find(after);
  return text.insert(text.find('\n', at) + 1, insert + "\n");
}

TEST(ZemaxFile, CoordinateBreakIsRefused) {
  expect_error(with_line("SURF 3", "  TYPE COORDBRK"), "test.zmx:23: SURF 3: TYPE COORDBRK is not supported (STANDARD and EVENASPH are)");
}
TEST(ZemaxFile, ToroidalSurfaceIsRefused) {
  expect_error(with_line("SURF 3", "  TYPE TOROIDAL"), "test.zmx:23: SURF 3: TYPE TOROIDAL is not supported (STANDARD and EVENASPH are)");
}
TEST(ZemaxFile, ParaxialSurfaceIsRefused) {
  expect_error(with_line("SURF 3", "  TYPE PARAXIAL"), "test.zmx:23: SURF 3: TYPE PARAXIAL is not supported (STANDARD and EVENASPH are)");
}
TEST(ZemaxFile, GridSagSurfaceIsRefused) {
  expect_error(with_line("SURF 3", "  TYPE GRID_SAG"), "test.zmx:23: SURF 3: TYPE GRID_SAG is not supported (STANDARD and EVENASPH are)");
}
TEST(ZemaxFile, MirrorIsRefused) {
  expect_error(with_line("SURF 3", "  GLAS MIRROR 0 0 1.5 40"), "test.zmx:23: SURF 3: GLAS MIRROR (a mirror) is not supported");
}
TEST(ZemaxFile, DecentreAndTiltAreRefused) {
  expect_error(with_line("SURF 3", "  DECX 0.1"), "test.zmx:23: SURF 3: DECX (a decentre) is not supported");
  expect_error(with_line("SURF 3", "  TILX 2"), "test.zmx:23: SURF 3: TILX (a tilt) is not supported");
}
TEST(ZemaxFile, NonSequentialFileIsRefused) {
  std::string text = triplet_zmx();
  text.replace(text.find("MODE SEQ"), 8, "MODE NSC");
  expect_error(text, "test.zmx:2: MODE NSC is not supported: only sequential (MODE SEQ) files");
}
TEST(ZemaxFile, MultiConfigurationIsRefused) {
  expect_error(triplet_zmx() + "MNUM 3 1\n", "test.zmx:48: MNUM 3: multi-configuration files (zooms) are not supported");
}
TEST(ZemaxFile, NonCircularAperturesAndObscurationsAreRefused) {
  expect_error(with_line("SURF 3", "  SQAP 2 2 0 0"), "test.zmx:23: SURF 3: SQAP (a rectangular aperture) is not supported");
  expect_error(with_line("SURF 3", "  OBSC 0 2"), "test.zmx:23: SURF 3: OBSC (an obscuration) is not supported");
  expect_error(with_line("SURF 3", "  CLAP 1 6 0"),
               "test.zmx:23: SURF 3: CLAP with an inner radius (an annular aperture) is not supported");
}
TEST(ZemaxFile, AfocalAndTelecentricSpacesAreRefused) {
  expect_error(with_line("GCAT", "FTYP 0 1 1 1 0 0 0"), "test.zmx:7: FTYP: telecentric object space is not supported");
  expect_error(with_line("GCAT", "FTYP 0 0 1 1 0 0 1"), "test.zmx:7: FTYP: afocal image space is not supported");
}
TEST(ZemaxFile, ObjectSpaceNumericalApertureIsRefused) {
  expect_error(with_line("GCAT", "OBNA 0.1"), "test.zmx:7: OBNA (an object-space numerical aperture as the aperture definition) is not supported");
}
TEST(ZemaxFile, MalformedValuesNameTheirLine) {
  expect_error(with_line("SURF 3", "  CURV abc"), "test.zmx:23: CURV: expected a finite number, found 'abc'");
  expect_error(with_line("SURF 3", "  PARM 9 1"), "test.zmx:23: SURF 3: PARM 9: expected an index 1..8");
  std::string gap = triplet_zmx();
  gap.replace(gap.find("SURF 3"), 6, "SURF 4");
  expect_error(gap, "test.zmx:22: SURF 4: expected SURF 3 (surfaces are numbered in order from 0)");
  std::string inf = triplet_zmx();
  inf.replace(inf.find("DISZ 3\n"), 7, "DISZ INFINITY\n");
  expect_error(inf, "test.zmx:20: SURF 2: DISZ INFINITY is only allowed on the object surface");
}
TEST(ZemaxFile, CountsAndTypeCodesMustBeWholeNumbersAnIntHolds) {
  // Found by fuzz_lens_file: FTYP 0280813217163 was cast to int (undefined behaviour).
  expect_error(with_line("GCAT", "FTYP 0280813217163"),
               "test.zmx:7: FTYP: expected a whole number of at most 10^9 as value 1, found '0280813217163'");
  expect_error(with_line("GCAT", "FTYP 0 0 2.5"), "test.zmx:7: FTYP: expected a whole number of at most 10^9 as value 3, found '2.5'");
  expect_error(with_line("SURF 3", "  GLAS N-BK7 1e300"),
               "test.zmx:23: GLAS: expected a whole number of at most 10^9 as value 2, found '1e300'");
}

TEST(ZemaxFile, CatalogueGlassesGoThroughTheLookupAndPickupsFollow) {
  std::string text = triplet_zmx();
  text.replace(text.find("GLAS ___BLANK 1 0 1.65 33"), 25, "GLAS SF2 0 0 1.5 40");
  text.replace(text.find("GLAS ___BLANK 1 0 1.69 55"), 25, "GLAS ___BLANK 2 3");
  const GlassLookup lookup = [](std::string_view name, std::span<const std::string> makers, const FileLoc&) {
    EXPECT_EQ(name, "SF2");
    EXPECT_EQ(makers.size(), 1u);
    return GlassIndex{1.64769, 33.85, std::nullopt};
  };
  const LensPrescription p = parse_zemax_text(text, "t.zmx", lookup);
  EXPECT_EQ(p.surfaces[2].ior, 1.64769);
  EXPECT_EQ(p.surfaces[2].glass_name, "SF2");
  EXPECT_EQ(p.surfaces[5].ior, 1.64769);  // picked up from SURF 3
}

// ---- shipped files ------------------------------------------------------------------

// Independent paraxial y-nu trace of a prescription's rows (Smith, Modern Optical
// Engineering §3), for EFL and BFD: a ray parallel to the axis at height 1.
std::pair<double, double> efl_bfd(const LensPrescription& p) {
  long double y = 1, nu = 0, n = 1;
  for (size_t i = 0; i < p.surfaces.size(); ++i) {
    const LensSurfaceSpec& s = p.surfaces[i];
    const long double n2 = s.ior == 0 ? 1 : s.ior;
    const long double c = (s.radius_mm == 0 ? 0 : 1 / (long double)s.radius_mm) + 2 * (long double)s.asphere_coefficients[0];
    nu -= y * (n2 - n) * c;
    n = n2;
    if (i + 1 < p.surfaces.size()) y += s.thickness_mm * nu / n;
  }
  const long double u = nu / n;
  return {double(-1 / u), double(-y / u)};
}

fs::path lens_dir() { return fs::path("lenses") / "zemax"; }  // tests run in the repository root

TEST(ZemaxFile, ShippedFilesMatchTheirSourcesAndAnIndependentParaxialTrace) {
  struct Expected {
    const char* file;
    double efl_mm, tolerance;  // as the source states it
  };
  // plano_hyperbolic / even_asphere: f = 50 mm by design (scripts/make_aspheric_lenses.py);
  // lens1.zmx: ENPD 8.333 for f/3 (optiland's Cooke triplet: EFL 25); lens_floa.zmx: none
  // stated (0 = only the trace); ef35mm_f2.0.zmx: "35mm" in its name, a nominal focal length.
  const Expected expected[] = {{"plano_hyperbolic_50mm.zmx", 50, 1e-3}, {"even_asphere_50mm.zmx", 50, 1e-3},
                               {"lens1.zmx", 25, 1e-3}, {"lens_floa.zmx", 0, 0}, {"ef35mm_f2.0.zmx", 35, 0.02}};
  int files = 0;
  for (const auto& entry : fs::directory_iterator(lens_dir())) {
    if (entry.path().extension() != ".zmx") continue;
    const std::string name = entry.path().filename().string();
    SCOPED_TRACE(name);
    const auto* e = std::find_if(std::begin(expected), std::end(expected), [&](const Expected& x) { return name == x.file; });
    ASSERT_NE(e, std::end(expected)) << "no expected values for a shipped file";
    const LensPrescription p = load_lens_file(entry.path().string());
    const LensSystem lens(p, 40);
    const ParaxialProperties q = compute_paraxial_properties(lens);
    const auto [efl, bfd] = efl_bfd(p);
    EXPECT_NEAR(q.efl_mm, efl, 1e-9 * efl);
    EXPECT_NEAR(q.bfd_mm, bfd, 1e-9 * efl);
    if (e->efl_mm > 0) {
      EXPECT_NEAR(q.efl_mm, e->efl_mm, e->tolerance * e->efl_mm);
    }
    ++files;
  }
  EXPECT_EQ(files, int(std::size(expected)));
}

TEST(ZemaxFile, AplanaticSingletsFocusOnAxisAtTheirStatedBackFocus) {
  // Designed free of spherical aberration on axis: the best-focus film distance equals the
  // paraxial BFD (50 mm) to a micrometre; the hyperboloid written as a polynomial agrees.
  for (const char* file : {"plano_hyperbolic_50mm.zmx", "even_asphere_50mm.zmx"}) {
    SCOPED_TRACE(file);
    LensSystem lens(load_lens_file((lens_dir() / file).string()), 50);
    EXPECT_NEAR(compute_paraxial_properties(lens).bfd_mm, 50, 1e-6);
    EXPECT_NEAR(best_focus_film_distance(lens, 1e9), 50, 1e-3);
  }
}

// The DISZ of the SURF block before the last one (the image surface), read from the text
// line by line: the distance to the image surface as the file writes it.
double distance_to_image_in_text(const std::string& text) {
  std::istringstream in(text);
  std::string line, disz_of_block, disz_before_last;
  while (std::getline(in, line)) {
    std::istringstream words(line);
    std::string key, value;
    words >> key >> value;
    if (key == "SURF") disz_before_last = disz_of_block, disz_of_block.clear();
    if (key == "DISZ") disz_of_block = value;
  }
  return std::stod(disz_before_last);
}

TEST(ZemaxFile, TheImageSurfaceSetsTheDefaultFilmDistance) {
  int files = 0;
  for (const auto& entry : fs::directory_iterator(lens_dir())) {
    if (entry.path().extension() != ".zmx") continue;
    SCOPED_TRACE(entry.path().string());
    std::ifstream f(entry.path(), std::ios::binary);
    const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    const std::optional<double> film = file_film_distance_mm(load_lens_file(entry.path().string()));
    ASSERT_TRUE(film.has_value());
    EXPECT_EQ(*film, distance_to_image_in_text(text));  // all shipped files are in mm
    ++files;
  }
  EXPECT_GE(files, 5);
  // In inches, scaled; other formats set none (their last thickness is information only).
  std::string inches = triplet_zmx();
  inches.replace(inches.find("UNIT MM"), 7, "UNIT IN");
  EXPECT_NEAR(file_film_distance_mm(parse(inches)).value(), 25.4 * distance_to_image_in_text(triplet_zmx()), 1e-12);
  EXPECT_FALSE(file_film_distance_mm(load_lens_file("lenses/dgauss.dat")).has_value());
  EXPECT_FALSE(file_film_distance_mm(load_lens_file("lenses/patents/1927-zeiss-biotar-de485798c.dat")).has_value());
}

TEST(ZemaxFile, StopSizingGivesTheFNumberTheSourceStates) {
  // ../shared/zemax/README.md: US00583336-2-scaled.zmx states F/4.5 (FNUM 4.5); lens2.zmx
  // "47728 Asphere F/1.5" (ENPD 15 over its 22.5 mm EFL). Shipped: lens1.zmx is optiland's
  // f/3 Cooke triplet (ENPD 8.333, EFL 25); the aplanatic singlets are f/2.08 by design
  // (ENPD 24, f = 50 mm: scripts/make_aspheric_lenses.py). The f-number here is the lens
  // library's EFL / entrance pupil from the sized stop, not the file's numbers.
  struct Case {
    fs::path file;
    double f_number, tolerance;
  };
  std::vector<Case> cases = {{lens_dir() / "lens1.zmx", 3.0, 2e-3},
                             {lens_dir() / "even_asphere_50mm.zmx", 50.0 / 24.0, 1e-4},
                             {lens_dir() / "plano_hyperbolic_50mm.zmx", 50.0 / 24.0, 1e-4}};
  const fs::path shared = fs::path("..") / "shared" / "zemax";
  if (fs::is_directory(shared)) {
    cases.push_back({shared / "US00583336-2-scaled.zmx", 4.5, 1e-6});
    cases.push_back({shared / "lens2.zmx", 1.5, 1e-3});
  }
  for (const Case& c : cases) {
    SCOPED_TRACE(c.file.string());
    const LensSystem lens(load_lens_file(c.file.string()), 40);
    EXPECT_NEAR(compute_paraxial_properties(lens).f_number, c.f_number, c.tolerance * c.f_number);
  }
}

// ---- ../shared/zemax -----------------------------------------------------------------

fs::path shared_dir() { return fs::path("..") / "shared" / "zemax"; }

TEST(ZemaxFile, SharedFilesLoadOrAreRefusedWithTheirReason) {
  if (!fs::is_directory(shared_dir())) GTEST_SKIP() << "../shared/zemax is not there";
  struct Case {
    const char* file;
    double efl_mm;        // ../shared/zemax/README.md's paraxial value (0: refused)
    const char* refusal;  // part of the message when refused
  };
  const Case cases[] = {
      {"lens1.zmx", 24.991, nullptr},  // README: 25.000 with its model nd (used here)...
      {"US00583336-2-scaled.zmx", 49.389, nullptr},
      {"ef35mm_f2.0.zmx", 35.508, nullptr},
      {"lens2.zmx", 22.499, nullptr},
      {"circular_aperture_example_without_aperture.zmx", 18.545, nullptr},
      {"TRH254-040-A-ML-Zemax.zmx", 40.413, nullptr},
      {"lens_floa.zmx", 20.211, nullptr},
      {"lens_thorlabs_iso_8859_1.zmx", 0, nullptr},
      {"HoO-V2C18Ex03.zmx", 0, "GLAS MIRROR (a mirror) is not supported"},
      {"HoO-V2C18Ex27.zmx", 0, "GLAS MIRROR (a mirror) is not supported"},
      {"zemax_double_gaussian.zmx", 0, "TYPE PARAXIAL is not supported"},
      {"US08427765-1.ZMX", 0, "unknown glass 'L-TIM28_MOLD'"},
      {"zmax_55278.zmx", 0, "unknown glass 'BK7'"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.file);
    const std::string path = (shared_dir() / c.file).string();
    if (c.refusal) {
      try {
        load_lens_file(path);
        ADD_FAILURE() << "loaded";
      } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find(c.refusal), std::string::npos) << e.what();
      }
      continue;
    }
    const LensPrescription p = load_lens_file(path);
    const ParaxialProperties q = compute_paraxial_properties(LensSystem(p, 40));
    EXPECT_NEAR(q.efl_mm, efl_bfd(p).first, 1e-9 * q.efl_mm);
    if (c.efl_mm > 0) {
      EXPECT_NEAR(q.efl_mm, c.efl_mm, 1e-3 * c.efl_mm);
    }
  }
}

}  // namespace
}  // namespace lr
