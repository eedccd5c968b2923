// open_lens_for_tool, which every `lensrender lens ...` tool uses to open its lens.
#include "app/lens_tool_options.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "core/error.h"

namespace lr {
namespace {

namespace fs = std::filesystem;

std::string error_of(const LensToolOptions& o, InfinityFocus mode) {
  try {
    open_lens_for_tool(o, mode);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(LensToolOptions, NoFilmMeansInfinityFocus) {
  // The double Gauss's back focal distance, ../shared/reference-lenses/README.md: 36.106 mm.
  const LensSystem lens = open_lens_for_tool({.lens = "lenses/dgauss.dat"}, InfinityFocus::Required);
  EXPECT_NEAR(lens.film_distance_mm(), 36.106, 1e-3);
  EXPECT_DOUBLE_EQ(lens.stop_diameter_mm(), lens.max_stop_diameter_mm());
  const LensSystem at = open_lens_for_tool({.lens = "lenses/dgauss.dat", .aperture_mm = 8, .film_mm = 37}, InfinityFocus::Required);
  EXPECT_DOUBLE_EQ(at.film_distance_mm(), 37.0);
  EXPECT_DOUBLE_EQ(at.stop_diameter_mm(), 8.0);
}

TEST(LensToolOptions, BadFilmAndStopNameTheirOption) {
  EXPECT_EQ(error_of({.lens = "lenses/dgauss.dat", .film_mm = -3}, InfinityFocus::IfReal).rfind("--film: ", 0), 0u);
  EXPECT_EQ(error_of({.lens = "lenses/dgauss.dat", .aperture_mm = -1}, InfinityFocus::IfReal).rfind("--aperture: ", 0), 0u);
  EXPECT_EQ(error_of({.lens = "lenses/dgauss.dat", .aperture_mm = 40}, InfinityFocus::IfReal).rfind("--aperture: ", 0), 0u);
}

TEST(LensToolOptions, ADivergingLensNeedsAFilmDistanceOnlyWhereFocusIsRequired) {
  // A biconcave singlet (f < 0): no real infinity focus.
  const fs::path path = fs::temp_directory_path() / "lensrender_test_diverging.dat";
  {
    std::ofstream f(path);
    f << "0 5 0 15\n-50 5 1.5 20\n50 0 1 20\n";
  }
  const LensToolOptions o{.lens = path.string()};
  EXPECT_EQ(error_of(o, InfinityFocus::Required).rfind("--film: this lens has no real infinity focus", 0), 0u);
  const LensSystem lens = open_lens_for_tool(o, InfinityFocus::IfReal);
  EXPECT_DOUBLE_EQ(lens.film_distance_mm(), 1.0);
  fs::remove(path);
}

}  // namespace
}  // namespace lr
