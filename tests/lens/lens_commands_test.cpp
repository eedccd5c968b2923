// `lensrender lens info|focus|list` through CLI11 (the same add_lens_commands main uses),
// and the ray dump CSV.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <numbers>
#include <regex>
#include <sstream>

#include <CLI/CLI.hpp>

#include "app/lens_commands.h"
#include "app/ray_dump.h"
#include "core/error.h"
#include "core/rng.h"
#include "core/sampling.h"
#include "lens_files/lens_file.h"
#include "optics/lens_analysis.h"
#include "pupils/exit_pupil.h"

namespace lr {
namespace {

namespace fs = std::filesystem;

// Runs `lensrender <args>` with the lens commands and returns what it printed.
std::string run(std::vector<std::string> args) {
  CLI::App app("lensrender");
  add_lens_commands(app);
  args.insert(args.begin(), "lensrender");
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  std::ostringstream captured;
  std::streambuf* old = std::cout.rdbuf(captured.rdbuf());
  try {
    app.parse(int(argv.size()), argv.data());
  } catch (...) {
    std::cout.rdbuf(old);
    throw;
  }
  std::cout.rdbuf(old);
  return captured.str();
}
// Words separated by single spaces.
std::string run(const std::string& command) {
  std::vector<std::string> words;
  std::istringstream in(command);
  for (std::string w; in >> w;) words.push_back(w);
  return run(words);
}

// The number after "key": in a JSON object (NaN if absent or null).
double json_value(const std::string& json, const std::string& key) {
  std::smatch m;
  if (!std::regex_search(json, m, std::regex("\"" + key + "\": (-?[0-9.eE+-]+)"))) return NAN;
  return std::stod(m[1]);
}

// The field_survey entry whose field_fraction is `fraction`, as its JSON text.
std::string survey_point(const std::string& json, double fraction) {
  const size_t start = json.find("\"field_survey\": [");
  if (start == std::string::npos) return "";
  std::string rest = json.substr(start);
  std::smatch m;
  const std::regex point("\\{[^{}]*\\}");
  for (auto it = std::sregex_iterator(rest.begin(), rest.end(), point); it != std::sregex_iterator(); ++it)
    if (json_value(it->str(), "field_fraction") == fraction) return it->str();
  return "";
}

// Film irradiance per unit radiance (sr) and ray survival at film point (h, 0, 0), estimated
// here independently of the command: uniform samples of the rear-element disk (weight
// area cos^4 / d^2, Kolb et al. 1995 eq. 4), traced one by one.
struct RearEstimate {
  double irradiance_sr = 0, std_error_sr = 0, survival = 0;
};
RearEstimate estimate_by_rear_disk(const LensSystem& lens, double h_mm, int rays) {
  const double d = lens.rear_z_mm(), r = rear_sampling_radius_mm(lens, h_mm);
  const double area = std::numbers::pi * r * r;
  Pcg32 rng(77);
  double sum = 0, sum2 = 0;
  int passed = 0;
  for (int i = 0; i < rays; ++i) {
    const Vec2d q = concentric_sample_disk({rng.next_double(), rng.next_double()}) * r;
    const Vec3d x{h_mm, 0, 0};
    const Vec3d dir = normalize(Vec3d{q.x, q.y, d} - x);
    LensRay out;
    if (!lens.trace_from_film({x, dir}, &out).passed()) continue;
    ++passed;
    const double c2 = dir.z * dir.z, w = area * c2 * c2 / (d * d);
    sum += w;
    sum2 += w * w;
  }
  RearEstimate e;
  e.irradiance_sr = sum / rays;
  e.std_error_sr = std::sqrt(std::max(0.0, sum2 / rays - e.irradiance_sr * e.irradiance_sr) / rays);
  e.survival = double(passed) / rays;
  return e;
}

class LensCommands : public ::testing::Test {
 protected:
  void SetUp() override { ::setenv("LENSRENDER_LENS_DIR", "lenses", 1); }
  void TearDown() override { ::unsetenv("LENSRENDER_LENS_DIR"); }
};

TEST_F(LensCommands, InfoJsonHasTheDocumentedKeys) {
  const std::string out = run("lens info lenses/dgauss.dat --json");
  ASSERT_EQ(out.front(), '{');
  ASSERT_EQ(out.substr(out.size() - 2), "}\n");
  // Reference values: ../shared/reference-lenses/README.md.
  EXPECT_NEAR(json_value(out, "efl_mm"), 50.358, 1e-3);
  EXPECT_NEAR(json_value(out, "bfd_mm"), 36.106, 1e-3);
  EXPECT_NEAR(json_value(out, "f_number"), 2.03, 5e-3);
  EXPECT_NEAR(json_value(out, "f_number_open"), 2.03, 5e-3);
  EXPECT_NEAR(json_value(out, "entrance_pupil_diameter_mm"), 24.81, 5e-3);
  EXPECT_NEAR(json_value(out, "exit_pupil_position_mm"), -17.77, 5e-3);
  EXPECT_NEAR(json_value(out, "exit_pupil_diameter_mm"), 26.54, 5e-3);
  EXPECT_NEAR(json_value(out, "total_track_mm"), 32.04, 1e-9);
  EXPECT_NEAR(json_value(out, "infinity_film_mm"), 36.106, 1e-3);
  EXPECT_NEAR(json_value(out, "ffd_mm"), 27.122, 1e-3);
  EXPECT_NE(out.find("\"surfaces\": [{"), std::string::npos);
  EXPECT_NE(out.find("\"name\": \"dgauss\""), std::string::npos);
}

TEST_F(LensCommands, InfoAtASmallerStop) {
  const std::string out = run("lens info dgauss --aperture 8.55 --json");
  EXPECT_NEAR(json_value(out, "f_number"), 2 * 2.03, 1e-2);
  EXPECT_NEAR(json_value(out, "f_number_open"), 2.03, 5e-3);
  EXPECT_THROW(run("lens info dgauss --aperture 30"), InputError);
  const std::string text = run("lens info dgauss.50mm");
  EXPECT_NE(text.find("effective focal length     50.358 mm"), std::string::npos) << text;
}

TEST_F(LensCommands, FieldSurveyOnAxisIsTheFNumbersSolidAngle) {
  // On the axis a lens that obeys the sine condition has E / L = pi sin^2(u') = pi / (4 N^2)
  // with N the (paraxial) f-number at infinity focus; the double Gauss nearly does (measured
  // spherical aberration moves it by ~1% at f/2).
  for (const char* stop : {"", " --aperture 8.55"}) {
    const std::string out = run(std::string("lens info dgauss --json") + stop);
    const std::string centre = survey_point(out, 0.0);
    ASSERT_FALSE(centre.empty()) << out;
    const double n = json_value(out, "f_number");
    EXPECT_NEAR(json_value(centre, "irradiance_sr"), std::numbers::pi / (4 * n * n), 0.02 * std::numbers::pi / (4 * n * n)) << stop;
    EXPECT_EQ(json_value(centre, "relative_illumination"), 1.0);
    EXPECT_EQ(json_value(centre, "film_radius_mm"), 0.0);
    EXPECT_GE(json_value(centre, "survival_pupil"), 0.9) << stop;  // issue 4
    EXPECT_GE(json_value(out, "pupil_build_s"), 0.0);
    EXPECT_NEAR(json_value(out, "film_mm"), json_value(out, "infinity_film_mm"), 1e-9);  // no --film: infinity focus
  }
}

TEST_F(LensCommands, FieldSurveyFollowsCosFourthWhereNothingVignettes) {
  // Stopped down to 4 mm the stop alone limits the beam at half the half-diagonal: the
  // relative illumination is cos^4 of the chief ray's angle to the film normal, with the
  // chief ray aimed at the paraxial exit pupil (from the y-nu trace, not from tracing).
  const std::string out = run("lens info dgauss --aperture 4 --json");
  const double pupil_to_film_mm = json_value(out, "film_mm") - json_value(out, "exit_pupil_position_mm");
  const std::string half = survey_point(out, 0.5);
  const double h = json_value(half, "film_radius_mm");
  EXPECT_NEAR(h, 0.25 * 43.27, 1e-9);
  const double tan_theta = h / pupil_to_film_mm, cos2 = 1 / (1 + tan_theta * tan_theta);
  EXPECT_NEAR(json_value(half, "relative_illumination"), cos2 * cos2, 0.015);
  // Fully open the rims cut the oblique beam (vignetting): far below cos^4 in the corner,
  // and stopping down lifts the corner relative to the centre.
  const std::string open = run("lens info dgauss --json");
  const std::string corner_open = survey_point(open, 1.0), corner_stopped = survey_point(out, 1.0);
  const double tan_corner = 0.5 * 43.27 / pupil_to_film_mm, cos2_corner = 1 / (1 + tan_corner * tan_corner);
  EXPECT_LT(json_value(corner_open, "relative_illumination"), 0.5 * cos2_corner * cos2_corner);
  EXPECT_GT(json_value(corner_stopped, "relative_illumination"), 2 * json_value(corner_open, "relative_illumination"));
}

TEST_F(LensCommands, FieldSurveyAgreesWithRearDiskTracing) {
  // The command's irradiance comes from exit-pupil sampling; here the same film points by
  // uniform rear-disk sampling: the two estimates agree within 4 combined standard errors,
  // and so does the rear survival (binomial). Film 37 mm (focused near), 30 mm diagonal.
  const std::string out = run("lens info dgauss --film 37 --film-diag 30 --field-rays 40000 --json");
  EXPECT_NEAR(json_value(out, "film_mm"), 37, 1e-12);
  EXPECT_NEAR(json_value(out, "field_rays"), 40000, 0);
  const LensSystem lens(load_lens_file("lenses/dgauss.dat"), 37.0);
  for (double fraction : {0.0, 0.5, 1.0}) {
    const std::string p = survey_point(out, fraction);
    ASSERT_FALSE(p.empty()) << fraction;
    EXPECT_NEAR(json_value(p, "film_radius_mm"), 15 * fraction, 1e-9);
    const RearEstimate e = estimate_by_rear_disk(lens, 15 * fraction, 40000);
    const double se = std::hypot(e.std_error_sr, json_value(p, "irradiance_std_error_sr"));
    EXPECT_NEAR(json_value(p, "irradiance_sr"), e.irradiance_sr, 4 * se) << fraction;
    const double survival = json_value(p, "survival_rear");
    EXPECT_NEAR(survival, e.survival, 4 * std::sqrt(2 * e.survival * (1 - e.survival) / 40000) + 1e-9) << fraction;
    EXPECT_GT(json_value(p, "survival_pupil"), survival) << fraction;
  }
}

TEST_F(LensCommands, FieldSurveyInText) {
  const std::string text = run("lens info wide.22mm --aperture 4 --field-rays 20000");
  EXPECT_NE(text.find("field survey by tracing"), std::string::npos) << text;
  EXPECT_NE(text.find("survival rear"), std::string::npos) << text;
  // One row per field position: percentage and film radius (half of 43.27 mm).
  EXPECT_TRUE(std::regex_search(text, std::regex("\n +0% +0\\.000 +1\\.0000 +[0-9.]+% +[0-9.]+%\n"))) << text;
  EXPECT_TRUE(std::regex_search(text, std::regex("\n +50% +10\\.818 +[0-9.]+ +[0-9.]+% +[0-9.]+%\n"))) << text;
  EXPECT_TRUE(std::regex_search(text, std::regex("\n +100% +21\\.635 +[0-9.]+ +[0-9.]+% +[0-9.]+%\n"))) << text;
  EXPECT_NE(text.find("exit-pupil tables built in"), std::string::npos) << text;
  // The fisheye's image circle ends inside the full-frame corner: there nothing passes in
  // either mode (black in both, never in one only).
  const std::string fisheye = run("lens info fisheye.10mm --field-rays 20000 --json");
  const std::string corner = survey_point(fisheye, 1.0);
  EXPECT_EQ(json_value(corner, "survival_rear") == 0, json_value(corner, "survival_pupil") == 0) << corner;
  EXPECT_GT(json_value(survey_point(fisheye, 0.5), "survival_pupil"), 0.9) << fisheye;
  // --field-rays 0: no survey; bad values are errors naming the option.
  EXPECT_EQ(run("lens info dgauss --field-rays 0 --json").find("field_survey"), std::string::npos);
  EXPECT_EQ(run("lens info dgauss --field-rays 0").find("field survey"), std::string::npos);
  try {
    run("lens info dgauss --film-diag -3");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("--film-diag:", 0), 0u) << e.what();
  }
  EXPECT_THROW(run("lens info dgauss --field-rays -1"), InputError);
}

TEST_F(LensCommands, FocusAtTenMetres) {
  const std::string out = run("lens focus lenses/dgauss.dat --distance 10 --json");
  EXPECT_NEAR(json_value(out, "film_mm"), 36.362, 1e-3);
  EXPECT_NEAR(json_value(out, "focus_distance_m"), 10, 1e-12);
  EXPECT_NEAR(json_value(out, "paraxial_film_mm"), json_value(out, "film_mm"), 1e-5);
  const std::string best = run("lens focus dgauss --distance 10 --best --json");
  EXPECT_NEAR(json_value(best, "thick_lens_film_mm"), 36.362, 1e-3);
  EXPECT_NEAR(json_value(best, "film_mm"), json_value(best, "best_film_mm"), 1e-12);
  const std::string inverse = run("lens focus dgauss --film 36.3627 --json");
  EXPECT_NEAR(json_value(inverse, "focus_distance_m"), 10, 0.05);
  EXPECT_NE(run("lens focus dgauss --film 30 --json").find("\"focus_distance_m\": null"), std::string::npos);
  try {
    run("lens focus dgauss --distance 0.05");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("--distance: 0.05 m is closer than dgauss can focus", 0), 0u) << e.what();
  }
  EXPECT_THROW(run("lens focus dgauss"), InputError);
}

TEST_F(LensCommands, ListShowsTheShippedLenses) {
  const std::string out = run("lens list --json");
  for (const char* name : {"\"dgauss\"", "\"dgauss.50mm\"", "\"wide.35mm\"", "\"fisheye.16mm\"", "\"kolb/dgauss\"",
                           "\"iset/reversed.telephoto.37deg.100mm\""})
    EXPECT_NE(out.find(name), std::string::npos) << name;
  EXPECT_EQ(out.find("\"error\""), std::string::npos) << out;
  EXPECT_NE(run("lens list").find("wide.35mm"), std::string::npos);
  // The patent lenses, one line each with EFL and f-number (lenses/patents/README.md: 99.9397 mm, f/1.14).
  EXPECT_NE(run("lens list").find("patents/1953-angenieux-double-gauss-us2701982 EFL   99.940 mm  f/1.14\n"),
            std::string::npos);
}

TEST_F(LensCommands, JsonEscapesStrings) {
  const fs::path dir = fs::temp_directory_path() / "lr_lens_commands_test";
  fs::create_directories(dir);
  const fs::path file = dir / "we\"ird.dat";
  std::ofstream(file) << "20 3 1.6 16\n0 2 0 10\n-20 0 1 16\n";
  const std::string out = run(std::vector<std::string>{"lens", "info", file.string(), "--json"});
  EXPECT_NE(out.find("\"name\": \"we\\\"ird\""), std::string::npos) << out;
  fs::remove_all(dir);
}

TEST(RayDump, WritesOneRowPerSurfaceHit) {
  const LensSystem lens(load_lens_file("lenses/dgauss.dat"), 36.36);
  const fs::path csv = fs::temp_directory_path() / "lr_ray_dump_test.csv";
  write_ray_dump(csv.string(), lens, 36, 24, 3, 8, 1);
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "ray_id,film_x_mm,film_y_mm,step,surface,x_mm,y_mm,z_mm,fate");
  int starts = 0, ends = 0, rows = 0;
  std::string last_fate = "exit";
  while (std::getline(in, line)) {
    ++rows;
    const std::string fate = line.substr(line.rfind(',') + 1);
    if (fate == "start") {
      ++starts;
      EXPECT_NE(last_fate, "passed");  // every ray ends dead or with its exit row
    }
    if (fate == "exit" || fate.rfind("blocked", 0) == 0 || fate == "missed_surface" || fate == "total_internal_reflection") ++ends;
    last_fate = fate;
  }
  EXPECT_EQ(starts, 9 * 8);
  EXPECT_EQ(ends, 9 * 8);
  EXPECT_GT(rows, 9 * 8 * 3);
  fs::remove(csv);
  EXPECT_THROW(write_ray_dump("/nonexistent-dir/x.csv", lens, 36, 24, 1, 1, 1), InputError);
}

// Colour (issue 9): per-element nd / Vd / glass, axial and lateral colour, --wavelength.
TEST_F(LensCommands, InfoShowsGlassDataAndColourErrors) {
  const std::string patent = "patents/1953-angenieux-double-gauss-us2701982";
  const std::string text = run("lens info " + patent + " --field-rays 0");
  EXPECT_NE(text.find("nd/Vd model"), std::string::npos) << text;
  EXPECT_NE(text.find("axial colour"), std::string::npos) << text;
  EXPECT_NE(text.find("lateral colour at  70%"), std::string::npos) << text;
  EXPECT_NE(text.find("lateral colour at 100%"), std::string::npos) << text;
  const std::string json = run("lens info " + patent + " --field-rays 0 --json");
  EXPECT_NE(json.find("\"dispersive\": true"), std::string::npos);
  // axial_color_mm: the paraxial film distance at F minus at C for the current focus (here
  // infinity: the back focal distances).
  const LensSystem lens(load_lens_file("lenses/" + patent + ".dat"), 50);
  const double axial = compute_paraxial_properties(lens.at_wavelength(kWavelengthF_nm)).bfd_mm -
                       compute_paraxial_properties(lens.at_wavelength(kWavelengthC_nm)).bfd_mm;
  EXPECT_NEAR(json_value(json, "axial_color_mm"), axial, 1e-6);
  EXPECT_NE(axial, 0);
  EXPECT_TRUE(std::isfinite(json_value(json, "axial_color_real_mm")));
  EXPECT_TRUE(std::isfinite(json_value(json, "field_70")));
  EXPECT_TRUE(std::isfinite(json_value(json, "field_100")));
  EXPECT_NE(json.find("\"vd\": 32.3,"), std::string::npos) << json;  // the first glass row's Vd
  // A lens without Vd: no colour, and says so.
  const std::string plain = run("lens info dgauss --field-rays 0 --json");
  EXPECT_NE(plain.find("\"dispersive\": false"), std::string::npos);
  EXPECT_EQ(json_value(plain, "axial_color_mm"), 0);
  EXPECT_NE(run("lens info dgauss --field-rays 0").find("none: no glass has dispersion data"), std::string::npos);
}

TEST_F(LensCommands, InfoAndFocusAtAWavelength) {
  const std::string patent = "patents/1953-angenieux-double-gauss-us2701982";
  const LensSystem lens(load_lens_file("lenses/" + patent + ".dat"), 50);
  const std::string json = run("lens info " + patent + " --field-rays 0 --json --wavelength 486.1327");
  EXPECT_NEAR(json_value(json, "efl_mm"), compute_paraxial_properties(lens.at_wavelength(kWavelengthF_nm)).efl_mm, 1e-6);
  EXPECT_NEAR(json_value(json, "wavelength_nm"), 486.1327, 1e-9);
  // The default is the d line: the file's indices.
  EXPECT_NEAR(json_value(run("lens info " + patent + " --field-rays 0 --json"), "efl_mm"),
              compute_paraxial_properties(lens).efl_mm, 1e-9);
  const double film_d = json_value(run("lens focus " + patent + " --distance 10 --json"), "film_mm");
  const double film_c = json_value(run("lens focus " + patent + " --distance 10 --json --wavelength 656.2725"), "film_mm");
  EXPECT_NEAR(film_c, film_distance_for_focus(lens.at_wavelength(kWavelengthC_nm), 10), 1e-9);
  EXPECT_NE(film_c, film_d);
  try {
    run("lens focus " + patent + " --distance 10 --wavelength 100");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("--wavelength: give a wavelength from 300 to 2500 nm", 0), 0u) << e.what();
  }
}

}  // namespace
}  // namespace lr
