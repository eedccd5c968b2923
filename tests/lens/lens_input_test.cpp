// Lens input hardening, second round (issues 25 and 27): deep JSON nesting, repeated keys,
// versions beyond an int, unknown ISET keys, surface limits, linear pickups and locating,
// encodings, unknown .zmx surface keywords, a diverging singlet with a virtual image, the
// aperture keywords' messages, an even asphere bulging past the film, tiny blade curvatures.
// Every expected value is analytic or the message the input must print.
#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <string>

#include "core/error.h"
#include "lens_files/lens_checks.h"
#include "lens_files/lens_file.h"
#include "lens_files/lens_json.h"
#include "lens_files/lens_text.h"
#include "lens_files/table_file.h"
#include "lens_files/zemax_file.h"
#include "optics/iris.h"
#include "optics/lens_analysis.h"
#include "optics/lens_system.h"
#include "pupils/exit_pupil.h"
#include "support/input_error.h"

namespace lr {
namespace {

using test::contains;
using test::error_of;

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// ---- JSON ----------------------------------------------------------------------------

// A lensrender JSON lens with the given surface objects, one per line from line 3.
std::string json_lens(const std::vector<std::string>& surfaces) {
  std::string text = "{\"format\": \"lensrender-lens\", \"version\": 1,\n \"surfaces\": [\n";
  for (size_t i = 0; i < surfaces.size(); ++i) text += "  " + surfaces[i] + (i + 1 < surfaces.size() ? ",\n" : "\n");
  return text + "]}\n";
}
const char* kFlatStop = R"({"radius_mm": 0, "thickness_mm": 2, "ior": 1, "semi_aperture_mm": 5, "stop": true})";

TEST(LensInput, DeepJsonNestingIsRefusedBeforeParsing) {
  // 100,000 levels overflowed the stack (issue 25); the 65th bracket is at column 65.
  const std::string deep(100000, '[');
  EXPECT_EQ(error_of([&] { parse_lens_json(deep, "deep.json"); }),
            "deep.json:1:65: invalid JSON: nested deeper than 64 arrays and objects");
  // Brackets inside strings are not nesting.
  const std::string quoted = json_lens({kFlatStop}).insert(1, "\"name\": \"" + std::string(500, '[') + "\", ");
  EXPECT_EQ(error_of([&] { parse_lens_json(quoted, "q.json"); }), "");
}

TEST(LensInput, RepeatedJsonKeyIsRefusedWithItsLine) {
  const std::string text = json_lens(
      {R"({"radius_mm": 50, "thickness_mm": 5, "ior": 1.5, "semi_aperture_mm": 10, "ior": 1.6})", kFlatStop});
  EXPECT_EQ(error_of([&] { parse_lens_json(text, "dup.json"); }),
            "dup.json:3:76: the key 'ior' appears twice in one object (JSON keeps only one)");
  // Keys compare decoded: \u0069or is "ior".
  const std::string escaped = json_lens(
      {R"({"radius_mm": 50, "thickness_mm": 5, "ior": 1.5, "semi_aperture_mm": 10, "\u0069or": 1.6})", kFlatStop});
  EXPECT_EQ(error_of([&] { parse_lens_json(escaped, "dup.json"); }),
            "dup.json:3:76: the key 'ior' appears twice in one object (JSON keeps only one)");
  // A syntax error keeps its own message even after a repeated key.
  EXPECT_TRUE(contains(error_of([&] { parse_lens_json(R"({"a": 1, "a": 2,)", "s.json"); }), "invalid JSON"));
}

TEST(LensInput, JsonVersionBeyondAnIntIsNotOne) {
  // 4294967297 = 2^32 + 1 was read through an int as 1 (issue 27).
  std::string text = json_lens({kFlatStop});
  text.replace(text.find("\"version\": 1"), 12, "\"version\": 4294967297");
  EXPECT_EQ(error_of([&] { parse_lens_json(text, "v.json"); }), "v.json:1:42: /version: expected version 1, found 4294967297");
}

TEST(LensInput, GlassNameWithNulIsShownEscaped) {
  const std::string text = json_lens({R"({"radius_mm": 0, "thickness_mm": 2, "glass": "N-BK\u00007", "semi_aperture_mm": 5, "stop": true})",
                                      R"({"radius_mm": -50, "thickness_mm": 0, "ior": 1, "semi_aperture_mm": 5})"});
  const std::string message = error_of([&] { parse_lens_json(text, "g.json"); });
  EXPECT_TRUE(contains(message, "unknown glass 'N-BK\\x007'")) << message;
}

TEST(LensInput, CrossingCapsNameTheFileLineOfTheOtherSurface) {
  // R = +-20 mm, 1 mm apart, 8 mm semi-aperture: the caps cross where 2 (20 - sqrt(400 - h^2))
  // = 1, h = sqrt(400 - 19.5^2) = 4.444 mm, well inside. The first surface starts on line 4.
  const std::string text = json_lens({kFlatStop, R"({"radius_mm": 20, "thickness_mm": 1, "ior": 1.5, "semi_aperture_mm": 8})",
                                      R"({"radius_mm": -20, "thickness_mm": 0, "ior": 1, "semi_aperture_mm": 8})"});
  const std::string message = error_of([&] { parse_lens_json(text, "x.json"); });
  EXPECT_TRUE(contains(message, "x.json:5:3: this surface crosses the surface on line 4 at height 4.444 mm")) << message;
}

// An ISET3d JSON lens (isetlens lensC.fileWrite): a singlet with the stop in front.
std::string iset_lens(const std::string& extra_root, const std::string& extra_surface, bool with_stop = true) {
  std::string text = "{\"name\": \"singlet\", \"type\": \"multi element lens\"" + extra_root + ",\n \"surfaces\": [\n";
  if (with_stop) text += R"(  {"radius": 0, "thickness": 2, "ior": 1, "semi_aperture": 5},)" "\n";
  text += R"(  {"radius": 50, "thickness": 5, "ior": 1.5, "semi_aperture": 10)" + extra_surface + "},\n";
  text += R"(  {"radius": -50, "thickness": 40, "ior": 1, "semi_aperture": 10}]})" "\n";
  return text;
}

TEST(LensInput, IsetJsonUnknownKeysWarnWithTheirLine) {
  const LensPrescription lens = parse_lens_json(iset_lens(", \"thickness_mm\": 3", ", \"asphere\": [1]"), "i.json");
  ASSERT_EQ(lens.warnings.size(), 2u);
  EXPECT_EQ(lens.warnings[0], "i.json:1:67: /thickness_mm: unknown key of an ISET lens, ignored");
  EXPECT_EQ(lens.warnings[1], "i.json:4:78: /surfaces/1/asphere: unknown key of an ISET lens, ignored");
  EXPECT_TRUE(parse_lens_json(iset_lens("", ""), "i.json").warnings.empty());
}

TEST(LensInput, IsetJsonWithoutAStopIsRefused) {
  // It reached an internal check of LensSystem (issue 25).
  EXPECT_EQ(error_of([] { parse_lens_json(iset_lens("", "", false), "n.json"); }),
            "n.json:2:14: /surfaces: no aperture stop (ISET marks it with a surface of radius 0)");
}

// ---- surface limits and linear work ----------------------------------------------------

TEST(LensInput, EveryFormatRefusesMoreSurfacesThanTheLimit) {
  // Flat surfaces alternating glass and air (1 mm apart), the first one the stop.
  const size_t n = kMaxLensSurfaces + 1;
  std::string table;
  for (size_t i = 0; i < n; ++i) table += i == 0 ? "0 1 0 10\n" : (i % 2 ? "1e6 1 1.5 10\n" : "1e6 1 1 10\n");
  EXPECT_EQ(error_of([&] { parse_lens_text(table, "t.dat"); }),
            "t.dat:129:1: more than 128 surfaces (real lenses have fewer than 100; lenses/FORMAT.md \"Limits\")");
  std::vector<std::string> surfaces(n, R"({"radius_mm": 0, "thickness_mm": 1, "ior": 1, "semi_aperture_mm": 5})");
  EXPECT_EQ(error_of([&] { parse_lens_json(json_lens(surfaces), "t.json"); }), "t.json:2:14: more than 128 surfaces (real lenses have fewer than 100; lenses/FORMAT.md \"Limits\")");
  std::string zmx = "MODE SEQ\n";
  for (size_t i = 0; i <= n; ++i) zmx += "SURF " + std::to_string(i) + "\n  DISZ 1\n";
  EXPECT_EQ(error_of([&] { parse_lens_file_bytes(zmx, "t.zmx"); }), "t.zmx:258:1: more than 128 surfaces (real lenses have fewer than 100; lenses/FORMAT.md \"Limits\")");
}

TEST(LensInput, LongPickupChainAndManyJsonSurfacesLoadInLinearTime) {
  // 126 flat lens surfaces in a .zmx (128 SURF blocks), each glass a pickup from two
  // surfaces before: one chain 63 deep (it was resolved by recursion, O(N^2) with N frames).
  // The glass is nd 1.6 throughout.
  std::string zmx = "MODE SEQ\nENPD 4\nSURF 0\n  DISZ INFINITY\n";
  const int lens_surfaces = int(kMaxLensSurfaces) - 2;
  for (int i = 1; i <= lens_surfaces; ++i) {
    zmx += "SURF " + std::to_string(i) + "\n  DISZ 1\n  DIAM 5\n";
    if (i == 1) zmx += "  STOP\n  GLAS ___BLANK 1 0 1.6 50\n";
    else if (i % 2 == 1) zmx += "  GLAS ___BLANK 2 " + std::to_string(i - 2) + "\n";
  }
  zmx += "SURF " + std::to_string(lens_surfaces + 1) + "\n  DISZ 0\n";
  const LensPrescription z = parse_lens_file_bytes(zmx, "chain.zmx");
  ASSERT_EQ(z.surfaces.size(), size_t(lens_surfaces));
  EXPECT_EQ(z.surfaces[size_t(lens_surfaces) - 2].ior, 1.6);
  EXPECT_EQ(z.surfaces[size_t(lens_surfaces) - 1].ior, 1.0);
  // 128 JSON surfaces, each located in one walk over the text.
  std::vector<std::string> surfaces;
  for (size_t i = 0; i < kMaxLensSurfaces; ++i)
    surfaces.push_back(i == 0 ? kFlatStop
                              : std::string(R"({"radius_mm": 0, "thickness_mm": 1, "ior": )") + (i % 2 ? "1.5" : "1") +
                                    R"(, "semi_aperture_mm": 5})");
  surfaces.back() = R"({"radius_mm": 0, "thickness_mm": 0, "ior": 1, "semi_aperture_mm": 5})";
  const LensPrescription j = parse_lens_json(json_lens(surfaces), "many.json");
  ASSERT_EQ(j.surfaces.size(), kMaxLensSurfaces);
  EXPECT_EQ(j.surfaces.back().source_line, int(kMaxLensSurfaces) + 2);  // surface i on line i + 3
}

// ---- encodings -------------------------------------------------------------------------

TEST(LensInput, Latin1CommentsAndLoneSurrogatesBecomeValidUtf8) {
  // "é" in ISO-8859-1 (0xE9) is U+00E9, 0xC3 0xA9 in UTF-8; `lens convert` writes it.
  const LensPrescription table = parse_lens_text("# caf\xE9\n0 2 0 10\n50 5 1.5 20\n-50 0 1 20\n", "l.dat");
  EXPECT_EQ(table.comments[0], " caf\xC3\xA9");
  EXPECT_NO_THROW(write_lens_json(table));
  // UTF-16 LE with a lone high surrogate (D800) before "A": U+FFFD, then "A".
  const std::string utf16("\xFF\xFE\x00\xD8\x41\x00", 6);
  EXPECT_EQ(decode_lens_file_text(utf16), "\xEF\xBF\xBD" "A");
  // A surrogate or an overlong form in "UTF-8" is not UTF-8: the bytes are read as Latin-1.
  EXPECT_FALSE(is_valid_utf8("\xED\xA0\x80"));
  EXPECT_FALSE(is_valid_utf8("\xC0\xAF"));
  EXPECT_FALSE(is_valid_utf8("\xF4\x90\x80\x80"));
  EXPECT_TRUE(is_valid_utf8("\xF4\x8F\xBF\xBF" "\xE2\x82\xAC"));
  EXPECT_EQ(decode_lens_file_text("\xED\xA0\x80"), "\xC3\xAD\xC2\xA0\xC2\x80");
}

// ---- Zemax -----------------------------------------------------------------------------

std::string lens1() { return read_file("lenses/zemax/lens1.zmx"); }  // tests run in the repository root

std::string insert_before(std::string text, const std::string& before, const std::string& line) {
  const size_t at = text.find(before);
  EXPECT_NE(at, std::string::npos) << before;
  return text.insert(text.rfind('\n', at) + 1, line + "\n");
}

TEST(LensInput, UnknownZemaxSurfaceKeywordKeepsTheSurfaceAndWarns) {
  const LensPrescription plain = parse_lens_file_bytes(lens1(), "lens1.zmx");
  EXPECT_TRUE(plain.warnings.empty());
  for (const std::string before : {"  GLAS N-SK16", "  CURV 0.08038", "  DISZ 5.514"}) {
    const std::string text = insert_before(lens1(), before, "  ZZZZ 0");
    const LensPrescription p = parse_lens_file_bytes(text, "lens1.zmx");
    ASSERT_EQ(p.surfaces.size(), plain.surfaces.size()) << before;
    for (size_t i = 0; i < p.surfaces.size(); ++i) {
      EXPECT_EQ(p.surfaces[i].radius_mm, plain.surfaces[i].radius_mm) << before << " surface " << i;
      EXPECT_EQ(p.surfaces[i].thickness_mm, plain.surfaces[i].thickness_mm) << before << " surface " << i;
      EXPECT_EQ(p.surfaces[i].ior, plain.surfaces[i].ior) << before << " surface " << i;
      EXPECT_EQ(p.surfaces[i].aperture_diameter_mm, plain.surfaces[i].aperture_diameter_mm) << before << " surface " << i;
    }
    const int line = int(std::count(text.begin(), text.begin() + long(text.find("  ZZZZ")), '\n')) + 1;
    ASSERT_EQ(p.warnings.size(), 1u);
    EXPECT_EQ(p.warnings[0], "lens1.zmx:" + std::to_string(line) +
                                 ":3: SURF 1: unknown keyword 'ZZZZ' ignored (lenses/FORMAT.md lists the keywords read)");
  }
  // N-SK16 (model glass nd 1.6207) behind SURF 1, not air.
  EXPECT_NEAR(plain.surfaces[0].ior, 1.6207, 1e-4);
}

TEST(LensInput, ZemaxGlassRulesAreSkippedAndThicIsRefused) {
  const std::string header = insert_before(lens1(), "SURF 0", "GLRS 1 0\nGSTD 0 100.000 100.000 0 1 1 0");
  const LensPrescription p = parse_lens_file_bytes(header, "lens1.zmx");
  EXPECT_TRUE(p.warnings.empty());
  const std::string thic = insert_before(lens1(), "  DISZ 5.514", "  THIC 3");
  EXPECT_EQ(error_of([&] { parse_lens_file_bytes(thic, "lens1.zmx"); }),
            "lens1.zmx:23: SURF 1: THIC (a thickness keyword other than DISZ) is not supported");
  const std::string no_disz = [] {
    std::string t = lens1();
    t.erase(t.find("  DISZ 5.514"), t.find('\n', t.find("  DISZ 5.514")) - t.find("  DISZ 5.514") + 1);
    return t;
  }();
  EXPECT_EQ(error_of([&] { parse_lens_file_bytes(no_disz, "lens1.zmx"); }),
            "lens1.zmx:20: SURF 1: no DISZ (the distance to the next surface)");
}

// A biconcave singlet R1 = -20, R2 = +20 mm, 2 mm of nd 1.5, with its virtual image 6.56 mm
// in front of the rear vertex (the last DISZ, negative, as Edmund's files give it).
std::string negative_singlet(const std::string& aperture = "ENPD 4") {
  return "MODE SEQ\nUNIT MM\n" + aperture +
         "\nFTYP 0 0 1 1 0 0 0\nYFLN 0\nSURF 0\n  DISZ INFINITY\nSURF 1\n  STOP\n  CURV -0.05\n  DISZ 2\n"
         "  GLAS ___BLANK 1 0 1.5 60\nSURF 2\n  CURV 0.05\n  DISZ -6.56\nSURF 3\n  DISZ 0\n";
}

TEST(LensInput, DivergingZemaxSingletLoadsWithItsLensmakerFocalLength) {
  const LensPrescription p = parse_lens_file_bytes(negative_singlet(), "neg.zmx");
  ASSERT_EQ(p.surfaces.size(), 2u);
  EXPECT_EQ(p.surfaces[1].thickness_mm, -6.56);  // the image distance, kept
  EXPECT_FALSE(file_film_distance_mm(p));        // but no film distance: the image is virtual
  // Thick-lens lensmaker's formula 1/f = (n - 1) [1/R1 - 1/R2 + (n - 1) d / (n R1 R2)].
  const double n = 1.5, r1 = -20, r2 = 20, d = 2;
  const double f = 1 / ((n - 1) * (1 / r1 - 1 / r2 + (n - 1) * d / (n * r1 * r2)));
  const LensSystem lens(p, 1.0);
  const ParaxialProperties props = compute_paraxial_properties(lens);
  EXPECT_NEAR(props.efl_mm, f, 1e-9 * std::abs(f));
  EXPECT_LT(props.efl_mm, 0);
  EXPECT_LT(infinity_focus_film_distance(lens), 0);  // the rear focal point is in front of the lens
}

TEST(LensInput, ZemaxApertureKeywordsNameThemselvesAndTheReason) {
  EXPECT_EQ(error_of([] { parse_lens_file_bytes(negative_singlet("ENPD -5"), "a.zmx"); }),
            "a.zmx:3: ENPD -5: the entrance pupil diameter must be positive");
  EXPECT_EQ(error_of([] { parse_lens_file_bytes(negative_singlet("FNUM -2"), "a.zmx"); }),
            "a.zmx:3: FNUM -2: the f-number must be positive");
  // The stop is at the front vertex, so ENPD is its diameter.
  EXPECT_EQ(error_of([] { parse_lens_file_bytes(negative_singlet("ENPD 1e300"), "a.zmx"); }),
            "a.zmx:3: ENPD 1e300: gives the stop (SURF 1) a diameter of 1e+300 mm, out of range (1e-06 to 1000000 mm)");
}

// ---- the film and the iris --------------------------------------------------------------

TEST(LensInput, EvenAsphereBulgingPastTheFilmNamesTheFilm) {
  // Rear surface sag A2 r^2 + A4 r^4 with A2 = -A4 a^2: 0 at the rim a = 10 mm, extreme
  // A4 a^4 / 4 = 2.5 mm at r = a / sqrt(2). Its sign is chosen so that it bulges toward the
  // film: the rim clears a film 1 mm away, the middle does not (an internal check, issue 25).
  for (const double sign : {1.0, -1.0}) {
    LensSurfaceSpec probe;
    probe.asphere_coefficients[0] = sign * 0.1;
    probe.asphere_coefficients[1] = -sign * 1e-3;
    probe.aperture_diameter_mm = 20;
    if (!(surface_shape_of(probe).sag_toward_film_mm(7.0710678) > 2)) continue;
    const std::string text = json_lens(
        {R"({"radius_mm": 0, "thickness_mm": 5, "ior": 1.5, "semi_aperture_mm": 10, "stop": true})",
         std::string(R"({"radius_mm": 0, "thickness_mm": 0, "ior": 1, "semi_aperture_mm": 10, "asphere_coefficients": [)") +
             (sign > 0 ? "0.1, -0.001" : "-0.1, 0.001") + "]}"});
    const LensSystem lens(parse_lens_json(text, "bulge.json"), 1.0);
    const std::string message = error_of([&] { ExitPupilSampler(lens, 21.6); });
    EXPECT_TRUE(contains(message, "--film: at film 1 mm the rear surface (line 4), an even asphere, bulges 2.5")) << message;
    return;
  }
  FAIL() << "neither sign bulges toward the film";
}

TEST(LensInput, TinyBladeCurvatureIsRefused) {
  // 1e-200: the arc radius R / c squared overflowed (a NaN stop, issue 25).
  EXPECT_EQ(error_of([] { validate_iris_shape({.blades = 6, .rotation_deg = 0, .curvature = 1e-200}); }),
            "--blade-curvature: a curvature below 1e-06 bows the blades by less than a millionth of the opening: give 0 "
            "for straight blades, found 1e-200");
  EXPECT_NO_THROW(validate_iris_shape({.blades = 6, .rotation_deg = 0, .curvature = 1e-6}));
  EXPECT_NO_THROW(validate_iris_shape({.blades = 6, .rotation_deg = 0, .curvature = 0}));
}

}  // namespace
}  // namespace lr
