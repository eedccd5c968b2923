// `lensrender lens info|focus|list` through CLI11 (the same add_lens_commands main uses),
// and the ray dump CSV.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <regex>
#include <sstream>

#include "app/lens_commands.h"
#include "app/ray_dump.h"
#include "core/error.h"
#include "lens/lens_file.h"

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

}  // namespace
}  // namespace lr
