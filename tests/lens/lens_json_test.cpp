// JSON lens files (lens_json.h): lossless round trip of every shipped lens, ISET3d's JSON
// lenses against the same lens as a table, and the messages for bad files.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

#include "core/error.h"
#include "lens_files/lens_file.h"
#include "lens_files/lens_json.h"
#include "lens_files/table_file.h"
#include "optics/lens_system.h"

namespace lr {
namespace {

namespace fs = std::filesystem;

void expect_same(const LensPrescription& a, const LensPrescription& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.nominal_focal_length_mm, b.nominal_focal_length_mm);
  EXPECT_EQ(a.comments, b.comments);
  EXPECT_EQ(a.stop_index, b.stop_index);
  ASSERT_EQ(a.surfaces.size(), b.surfaces.size());
  for (size_t i = 0; i < a.surfaces.size(); ++i) {
    SCOPED_TRACE(i);
    const LensSurfaceSpec &x = a.surfaces[i], &y = b.surfaces[i];
    EXPECT_EQ(x.radius_mm, y.radius_mm);
    EXPECT_EQ(x.thickness_mm, y.thickness_mm);
    EXPECT_EQ(x.ior, y.ior);
    EXPECT_EQ(x.aperture_diameter_mm, y.aperture_diameter_mm);
    EXPECT_EQ(x.abbe_number, y.abbe_number);
    EXPECT_EQ(x.is_stop, y.is_stop);
    EXPECT_EQ(x.conic, y.conic);
    EXPECT_EQ(x.asphere_coefficients, y.asphere_coefficients);
    EXPECT_EQ(x.glass_name, y.glass_name);
    EXPECT_EQ(x.glass.has_value(), y.glass.has_value());
    if (x.glass && y.glass) {
      EXPECT_EQ(x.glass->label(), y.glass->label());
    }
  }
}

TEST(LensJson, EveryShippedLensRoundTripsBitForBit) {
  int lenses = 0;
  for (const auto& entry : fs::recursive_directory_iterator("lenses")) {
    const std::string ext = entry.path().extension().string();
    if (ext != ".dat" && ext != ".zmx") continue;
    SCOPED_TRACE(entry.path().string());
    const LensPrescription original = load_lens_file(entry.path().string());
    const std::string json = write_lens_json(original);
    const LensPrescription back = parse_lens_json(json, "back.json");
    expect_same(original, back);
    EXPECT_EQ(write_lens_json(back), json);  // and writing is stable
    ++lenses;
  }
  EXPECT_GE(lenses, 25);
}

// A singlet (stop in front) with the glass behind its first surface given by `glass_keys`.
std::string singlet_json(const std::string& glass_keys) {
  return R"({"format": "lensrender-lens", "version": 1, "name": "t", "surfaces": [
      {"radius_mm": 0, "thickness_mm": 2, "ior": 1, "semi_aperture_mm": 8, "stop": true},
      {"radius_mm": 50, "thickness_mm": 5, )" + glass_keys + R"(, "semi_aperture_mm": 10},
      {"radius_mm": -50, "thickness_mm": 40, "ior": 1, "semi_aperture_mm": 10}]})";
}

TEST(LensJson, AGlassNameMakesTheMediumTheCatalogueGlass) {
  // SCHOTT N-BK7's published nd = 1.5168 and Vd = 64.17 (SCHOTT data sheet), so
  // nF - nC = (nd - 1) / Vd = 0.008054; CDGM's F2 (nd 1.61293) is not SCHOTT's (1.62004).
  const LensPrescription bk7 = parse_lens_json(singlet_json(R"("glass": "n-bk7", "glass_catalog": "schott")"), "g.json");
  const LensSurfaceSpec& s = bk7.surfaces[1];
  ASSERT_TRUE(s.glass.has_value());
  EXPECT_EQ(s.glass->label(), "SCHOTT N-BK7");
  EXPECT_NEAR(s.ior, 1.5168, 1e-5);
  ASSERT_TRUE(s.abbe_number.has_value());
  EXPECT_NEAR(*s.abbe_number, 64.17, 0.01);
  const LensSystem lens(bk7, 40);
  EXPECT_TRUE(lens.is_dispersive());
  EXPECT_NEAR(lens.index_behind(1, 486.1327) - lens.index_behind(1, 656.2725), 0.5168 / 64.17, 2e-6);
  EXPECT_EQ(lens.index_behind(1, kWavelengthD_nm), s.ior);
  const LensPrescription f2 = parse_lens_json(singlet_json(R"("glass": "F2", "glass_catalog": "CDGM")"), "g.json");
  EXPECT_NEAR(f2.surfaces[1].ior, 1.61293, 1e-5);
  // Beside the glass, ior and abbe_number are allowed when they are the glass's own.
  EXPECT_NO_THROW(parse_lens_json(singlet_json(R"("glass": "N-BK7", "ior": 1.5168, "abbe_number": 64.17)"), "g.json"));
  // And written back by lens convert with its maker: the same glass after a round trip.
  const LensPrescription back = parse_lens_json(write_lens_json(f2), "back.json");
  ASSERT_TRUE(back.surfaces[1].glass.has_value());
  EXPECT_EQ(back.surfaces[1].glass->label(), "CDGM F2");
  EXPECT_EQ(back.surfaces[1].ior, f2.surfaces[1].ior);
}

TEST(LensJson, BadGlassesNameTheValueItsLineAndTheClosestNames) {
  auto message = [](const std::string& keys) {
    try {
      parse_lens_json(singlet_json(keys), "g.json");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string unknown = message(R"("glass": "N-BK8")");
  EXPECT_NE(unknown.find("g.json:3:"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("N-BK7"), std::string::npos) << unknown;  // among the closest names
  const std::string maker = message(R"("glass": "N-BK7", "glass_catalog": "ACME")");
  EXPECT_NE(maker.find("/surfaces/1/glass_catalog"), std::string::npos) << maker;
  EXPECT_NE(maker.find("SCHOTT"), std::string::npos) << maker;
  const std::string ior = message(R"("glass": "N-BK7", "ior": 1.6)");
  EXPECT_NE(ior.find("/surfaces/1/ior: is not the nd of SCHOTT N-BK7"), std::string::npos) << ior;
  const std::string vd = message(R"("glass": "N-BK7", "abbe_number": 40)");
  EXPECT_NE(vd.find("/surfaces/1/abbe_number: is not the Vd"), std::string::npos) << vd;
  const std::string alone = message(R"("ior": 1.5, "glass_catalog": "SCHOTT")");
  EXPECT_NE(alone.find("/surfaces/1/glass_catalog: only with"), std::string::npos) << alone;
  EXPECT_NE(message(R"("glass": 7)").find("expected a glass name"), std::string::npos);
  EXPECT_NE(message(R"("abbe_number": 60)").find("missing \"ior\""), std::string::npos);
}

TEST(LensJson, RadiusOrCurvatureAndDefaults) {
  const char* text = R"({"format": "lensrender-lens", "version": 1, "name": "t",
    "surfaces": [
      {"curvature_per_mm": 0.03125, "thickness_mm": 4, "ior": 1.62, "abbe_number": 60, "semi_aperture_mm": 12},
      {"radius_mm": -512, "thickness_mm": 3, "ior": 1, "semi_aperture_mm": 12},
      {"radius_mm": 0, "thickness_mm": 5, "ior": 1, "semi_aperture_mm": 7, "stop": true},
      {"radius_mm": -30, "thickness_mm": 2, "ior": 1.5, "semi_aperture_mm": 9, "conic": -1.5,
       "asphere_coefficients": [0, 1e-5, -2e-8]},
      {"radius_mm": 0, "thickness_mm": 40, "ior": 1, "semi_aperture_mm": 9}]})";
  const LensPrescription p = parse_lens_json(text, "t.json");
  ASSERT_EQ(p.surfaces.size(), 5u);
  EXPECT_EQ(p.surfaces[0].radius_mm, 32);
  EXPECT_EQ(p.surfaces[0].abbe_number, 60);
  EXPECT_EQ(p.stop_index, 2);
  EXPECT_EQ(p.surfaces[3].conic, -1.5);
  EXPECT_EQ(p.surfaces[3].asphere_coefficients[1], 1e-5);
  EXPECT_EQ(p.surfaces[3].asphere_coefficients[3], 0);
  EXPECT_EQ(p.surfaces[4].thickness_mm, 40);  // the image distance
  const LensSystem lens(p, 40);
  EXPECT_EQ(lens.surfaces()[3].shape.kind, SurfaceKind::EvenAsphere);
  EXPECT_EQ(lens.surfaces()[4].shape.kind, SurfaceKind::Flat);
}

TEST(LensJson, ReadsIsetJsonLensesAsTheirTables) {
  // ISET3d's JSON (isetlens lensC.fileWrite) of a pbrt-style table: radius 0 is the stop.
  const char* iset = R"({"name": "dgauss.22deg.3.0mm", "description": "Double Gauss", "type": "multi element lens",
    "surfaces": [
      {"conic_constant": 0, "ior": 1.67, "radius": 29.475, "semi_aperture": 12.7, "thickness": 3.76},
      {"conic_constant": 0, "ior": 1, "radius": 84.83, "semi_aperture": 12.7, "thickness": 2},
      {"conic_constant": 0, "ior": 1, "radius": 0, "semi_aperture": [7, 7], "thickness": 4},
      {"conic_constant": 0, "ior": 1.603, "radius": -40, "semi_aperture": 8, "thickness": 2},
      {"conic_constant": 0, "ior": 1, "radius": -60, "semi_aperture": 8, "thickness": 0}]})";
  const char* table =
      "29.475 3.76 1.67 25.4\n84.83 2 1 25.4\n0 4 0 14\n-40 2 1.603 16\n-60 0 1 16\n";
  const LensPrescription a = parse_lens_json(iset, "d.json");
  const LensPrescription b = parse_lens_text(table, "d.dat", LensFileFormat::Pbrt);
  EXPECT_EQ(a.format, LensFileFormat::IsetJson);
  ASSERT_EQ(a.surfaces.size(), b.surfaces.size());
  EXPECT_EQ(a.stop_index, b.stop_index);
  for (size_t i = 0; i < a.surfaces.size(); ++i) {
    EXPECT_EQ(a.surfaces[i].radius_mm, b.surfaces[i].radius_mm);
    EXPECT_EQ(a.surfaces[i].aperture_diameter_mm, b.surfaces[i].aperture_diameter_mm);
    EXPECT_EQ(a.surfaces[i].thickness_mm, b.surfaces[i].thickness_mm);
  }
}

void expect_error(const std::string& text, const std::string& message) {
  try {
    parse_lens_json(text, "bad.json");
    ADD_FAILURE() << "no error; expected: " << message;
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), message);
  }
}

// "bad.json:LINE:COLUMN" of the first `needle` after `from` in `text`, by counting newlines.
std::string where_in(const std::string& text, const std::string& needle, const std::string& from = "") {
  const size_t offset = text.find(needle, text.find(from));
  EXPECT_NE(offset, std::string::npos) << needle;
  const size_t line_start = text.rfind('\n', offset);
  const size_t line = 1 + size_t(std::count(text.begin(), text.begin() + std::ptrdiff_t(offset), '\n'));
  const size_t column = offset - (line_start == std::string::npos ? 0 : line_start + 1) + 1;
  return "bad.json:" + std::to_string(line) + ":" + std::to_string(column);
}

TEST(LensJson, BadFilesNameTheValueAndItsLine) {
  const std::string head = "{\"format\": \"lensrender-lens\", \"version\": 1,\n \"surfaces\": [\n  ";
  const std::string stop = R"({"radius_mm": 0, "thickness_mm": 1, "ior": 1, "semi_aperture_mm": 5, "stop": true})";
  expect_error("{\"surfaces\": [\n  {\"radius\": 1,,}]}", "bad.json:2:16: invalid JSON: syntax error while parsing object key - unexpected ','; expected string literal");
  // A number beyond a double's range (fuzz_lens_file: nlohmann throws out_of_range, not parse_error).
  expect_error("{\"surfaces\": [\n  {\"radius\": 18e308}]}", "bad.json:2:14: invalid JSON: a number out of range (18e308)");
  std::string text = head + stop + ",\n  " + R"({"radius_mm": 10, "thickness": 1, "ior": 1, "semi_aperture_mm": 5}]})";
  expect_error(text, where_in(text, "1, \"ior\": 1, \"semi", "\"thickness\"") + ": /surfaces/1/thickness: unknown key");
  text = head + R"({"radius_mm": 10, "curvature_per_mm": 0.1, "thickness_mm": 1, "ior": 1, "semi_aperture_mm": 5}]})";
  expect_error(text, where_in(text, "{\"radius_mm\"") + ": /surfaces/0: give exactly one of \"radius_mm\" and \"curvature_per_mm\"");
  text = head + stop + ",\n\n  " + R"({"radius_mm": 10, "thickness_mm": 1, "ior": 1}]})";
  expect_error(text, "bad.json:5:3: /surfaces/1: missing \"semi_aperture_mm\"");
  text = head + R"({"radius_mm": "ten", "thickness_mm": 1, "ior": 1, "semi_aperture_mm": 5}]})";
  expect_error(text, where_in(text, "\"ten\"") + ": /surfaces/0/radius_mm: expected a number, found \"ten\"");
  // The whole-lens checks name the surface's line.
  text = head + R"({"radius_mm": 10, "thickness_mm": 1, "ior": 1, "semi_aperture_mm": 5}]})";
  expect_error(text, "bad.json:3:3: no aperture stop");
  expect_error(R"({"format": "lensrender-lens", "version": 2, "surfaces": []})", "bad.json:1:42: /version: expected version 1, found 2");
  text = "{\"surfaces\": [{\"radius\": 10, \"thickness\": 1, \"ior\": 1.5,\n \"semi_aperture\": [5, 4]}]}";
  expect_error(text, "bad.json:2:19: /surfaces/0/semi_aperture: an elliptical aperture is not supported (the two semi-apertures differ)");
  // Keys and strings holding brackets, commas and escaped quotes do not mislead the walk.
  text = "{\"format\": \"lensrender-lens\", \"version\": 1, \"comments\": [\"a],{\\\"b\\\"\", \"[\"],\n \"surfaces\": [\n  " +
         stop + ",\n  " + R"({"radius_mm": 10, "thickness_mm": 1, "ior": "x", "semi_aperture_mm": 5}]})";
  expect_error(text, "bad.json:4:47: /surfaces/1/ior: expected a number, found \"x\"");
}

}  // namespace
}  // namespace lr
