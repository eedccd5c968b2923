// The shipped patent lenses (lenses/patents/): every file loads without --lens-format, its
// paraxial EFL and f-number agree with the values an independent Python y-nu trace wrote
// into its header, the last thickness is the image distance, and every glass row has Vd.
#include <gtest/gtest.h>

#include <filesystem>
#include <regex>
#include <string>

#include "lens_files/lens_file.h"
#include "optics/lens_analysis.h"
#include "optics/lens_system.h"

namespace lr {
namespace {

namespace fs = std::filesystem;

double header_number(const LensPrescription& p, const std::string& label) {
  const std::regex re("\\s*" + label + "\\s*([-0-9.]+).*");
  for (const std::string& c : p.comments) {
    std::smatch m;
    if (std::regex_match(c, m, re)) return std::stod(m[1]);
  }
  ADD_FAILURE() << p.path << ": no header line '" << label << "'";
  return NAN;
}

TEST(PatentLenses, AllFifteenLoadAsPbrtWithAnImageDistanceAndMatchTheirHeaders) {
  int files = 0;
  for (const auto& entry : fs::directory_iterator("lenses/patents")) {
    if (entry.path().extension() != ".dat") continue;
    ++files;
    SCOPED_TRACE(entry.path().string());
    const LensPrescription rx = load_lens_file(entry.path().string());
    EXPECT_EQ(rx.format, LensFileFormat::Pbrt);
    EXPECT_GT(rx.surfaces.back().thickness_mm, 0);
    for (const LensSurfaceSpec& s : rx.surfaces)
      EXPECT_EQ(s.abbe_number.has_value(), s.ior > 1) << "line " << s.source_line;
    const LensSystem lens(rx, rx.surfaces.back().thickness_mm);
    const ParaxialProperties p = compute_paraxial_properties(lens);
    const double efl = header_number(rx, "EFL \\(paraxial, computed\\):");
    EXPECT_NEAR(p.efl_mm, efl, 1e-4 * efl);
    EXPECT_NEAR(p.f_number_open, header_number(rx, "f-number \\(paraxial, stop fully open\\):"), 0.006);
  }
  EXPECT_EQ(files, 15);
}

TEST(PatentLenses, FindsThemByName) {
  ::setenv("LENSRENDER_LENS_DIR", "lenses", 1);
  EXPECT_EQ(resolve_lens_path("patents/1953-angenieux-double-gauss-us2701982"),
            "lenses/patents/1953-angenieux-double-gauss-us2701982.dat");
  ::unsetenv("LENSRENDER_LENS_DIR");
}

}  // namespace
}  // namespace lr
