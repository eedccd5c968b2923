// The camera experiments of issue 5 as tests, through the built `lensrender` on the shipped
// scenes: the sharpness of a focus-chart target peaks at the film distance that `lens focus`
// predicts for its depth; between two stop diameters where the stop alone limits the axial
// beam the centre irradiance scales with the stop area; autofocus on the chart's centre
// target gives the film distance `lens focus` predicts for its depth.
//
// Small renders (64 x 64 px or less) on a small film diagonal: a crop of the image centre
// at the pixel pitch that the test needs, without rendering the whole frame.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "io/image_io.h"
#include "lens_files/lens_file.h"
#include "lens_tools/lens_plots.h"
#include "optics/lens_analysis.h"
#include "optics/lens_system.h"

namespace fs = std::filesystem;

namespace lr {
namespace {

const std::string kBinary = LR_LENSRENDER_BINARY;
const std::string kSourceDir = LR_SOURCE_DIR;

class Experiment : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    m_dir = fs::temp_directory_path() / ("lensrender_experiment_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(m_dir);
    fs::create_directories(m_dir);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(m_dir);
  }

  // Runs lensrender with `args` (shell syntax) from the source tree, so the shipped scene and
  // lens paths work; outputs go to the test's folder (pass -o with out()). Returns the exit
  // code; stderr is kept for the failure message.
  int run(const std::string& args) {
    const std::string cmd = "cd '" + kSourceDir + "' && '" + kBinary + "' " + args + " -q --threads 1 2>'" +
                            (m_dir / "stderr.txt").string() + "'";
    const int status = std::system(cmd.c_str());
    std::ifstream f(m_dir / "stderr.txt");
    m_stderr.assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  std::string out(const std::string& name) const { return (m_dir / name).string(); }

  fs::path m_dir;
  std::string m_stderr;
};

// A float attribute of an image file's header ("lensrender:film_distance_mm"); NaN if absent.
float read_float_attribute(const std::string& path, const std::string& name) {
  auto in = OIIO::ImageInput::open(path);
  EXPECT_TRUE(in) << path << ": " << OIIO::geterror();
  return in ? in->spec().get_float_attribute(name, NAN) : NAN;
}

LensSystem load_dgauss(double film_mm) {
  return LensSystem(load_lens_file(kSourceDir + "/lenses/dgauss.dat"), film_mm);
}

// Rec. 709 luminance of pixel (x, y) of a linear RGB(A) image.
double luminance(const LoadedImage& img, int x, int y) {
  const float* p = &img.pixels[(size_t(y) * size_t(img.width) + size_t(x)) * size_t(img.channels)];
  return 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2];
}

// Variance of the 4-neighbour Laplacian of the luminance over the centred square of side
// `side_px`, divided by the squared mean luminance there, so that the small change of image
// brightness with film distance (magnification changes the exit pupil's solid angle) does
// not count as sharpness.
double normalised_laplacian_variance(const LoadedImage& img, int side_px) {
  const int x0 = (img.width - side_px) / 2, y0 = (img.height - side_px) / 2;
  double sum = 0, sum2 = 0, sum_lum = 0;
  int n = 0;
  for (int y = y0; y < y0 + side_px; ++y)
    for (int x = x0; x < x0 + side_px; ++x) {
      const double lap = luminance(img, x - 1, y) + luminance(img, x + 1, y) + luminance(img, x, y - 1) +
                         luminance(img, x, y + 1) - 4 * luminance(img, x, y);
      sum += lap;
      sum2 += lap * lap;
      sum_lum += luminance(img, x, y);
      ++n;
    }
  const double mean = sum / n, mean_lum = sum_lum / n;
  return (sum2 / n - mean * mean) / (mean_lum * mean_lum);
}

TEST_F(Experiment, TargetSharpnessPeaksAtTheFilmDistanceLensFocusPredicts) {
  // focus_chart.gltf: the 2 m target (a Siemens star, 0.24 m wide) sits on the axis, 2 m from
  // the film plane. The prediction: the thick-lens focus of the double Gauss for 2 m.
  const double predicted_mm = film_distance_for_focus(load_dgauss(36.36), 2.0);
  // Sanity of the prediction, independently of the lens library's focusing: Newton's
  // equation x x' = f^2 about the focal points, x = 2000 mm - (front focal distance +
  // front vertex to film), puts the focus f^2 / x beyond the back focal distance.
  const ParaxialProperties p = compute_paraxial_properties(load_dgauss(36.36));
  const double x_mm = 2000.0 - (p.ffd_mm + p.total_track_mm + predicted_mm);
  EXPECT_NEAR(predicted_mm, p.bfd_mm + p.efl_mm * p.efl_mm / x_mm, 0.002);

  // A 10 mm film diagonal, 64 x 64 px: 0.11 mm pixels over the centre 7 mm of the film,
  // where the target's image (~6.2 mm) fills the frame. Fully open (f/2.0), a film offset d
  // blurs a point into a disc of diameter ~ d / N_working ~ d / 2.1: the sweep spacing of
  // 0.15 mm adds ~0.07 mm (0.65 px) of blur per step, which the star's spokes (period 3.5 px
  // at 20 px from its centre) show clearly. Best focus of the real rays is within 0.005 mm of
  // the thick-lens focus at this stop (`lens focus --best`), far below the spacing.
  constexpr int kPoints = 7;
  constexpr double kSpacingMm = 0.15;
  std::ostringstream films;
  films.precision(10);
  films << predicted_mm - 3 * kSpacingMm << ':' << predicted_mm + 3 * kSpacingMm << ':' << kPoints;
  ASSERT_EQ(run("--lens lenses/dgauss.dat scenes/focus_chart.gltf --film " + films.str() +
                " --film-diag 10 --resolution 64x64 --spp 16 --no-contact-sheet -o " + out("chart.exr")),
            0)
      << m_stderr;

  std::vector<std::pair<double, double>> by_film;  // (film distance from the metadata, sharpness)
  for (const auto& entry : fs::directory_iterator(m_dir)) {
    if (entry.path().extension() != ".exr") continue;
    const LoadedImage img = read_image(entry.path().string());
    ASSERT_EQ(img.width, 64);
    by_film.emplace_back(read_float_attribute(entry.path().string(), "lensrender:film_distance_mm"),
                         normalised_laplacian_variance(img, 40));
  }
  ASSERT_EQ(by_film.size(), size_t(kPoints));
  std::sort(by_film.begin(), by_film.end());
  std::ostringstream curve;
  for (const auto& [film, s] : by_film) curve << film << " mm: " << s << "\n";
  const auto best = std::max_element(by_film.begin(), by_film.end(),
                                     [](const auto& a, const auto& b) { return a.second < b.second; });
  EXPECT_NEAR(best->first, predicted_mm, 0.5 * kSpacingMm) << "predicted " << predicted_mm << " mm\n" << curve.str();
  // A peak, not a plateau: the ends of the sweep (0.45 mm off, ~2 px of blur) are much softer.
  EXPECT_GT(best->second, 2 * by_film.front().second) << curve.str();
  EXPECT_GT(best->second, 2 * by_film.back().second) << curve.str();
  std::cout << "sharpness (Laplacian variance / mean^2) against film distance, predicted " << predicted_mm
            << " mm:\n" << curve.str();
}


// Mean and standard error of the mean of the luminance over the whole image (pixels are
// independent estimates: the sampler is keyed on the pixel).
std::pair<double, double> mean_and_standard_error(const LoadedImage& img) {
  double sum = 0, sum2 = 0;
  const int n = img.width * img.height;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const double v = luminance(img, x, y);
      sum += v;
      sum2 += v * v;
    }
  const double mean = sum / n;
  return {mean, std::sqrt(std::max(0.0, sum2 / n - mean * mean) / (n - 1))};
}

// sin^2 of the marginal ray's angle at the film centre: the widest ray from the axial film
// point that the real lens passes (bisection on the tracer of the lens library, which is
// tested on its own; the renderer's camera and pupil sampling are not involved).
double marginal_sin2(const LensSystem& lens) {
  double lo = 0, hi = 1.0;  // radians; 1 rad is far outside any of these beams
  for (int i = 0; i < 60; ++i) {
    const double t = 0.5 * (lo + hi);
    LensRay out;
    (lens.trace_from_film({{0, 0, 0}, {std::sin(t), 0, std::cos(t)}}, &out).passed() ? lo : hi) = t;
  }
  return std::sin(lo) * std::sin(lo);
}

TEST_F(Experiment, CentreIrradianceScalesWithTheStopAreaWhereTheStopLimitsTheBeam) {
  // At 8 and 4 mm the stop alone limits the axial beam of the double Gauss. Fully open
  // (17.1 mm) the rim of surface 2 clips it instead, and a stop series from there would
  // not follow the area.
  LensSystem lens = load_dgauss(36.36);
  EXPECT_NE(compute_paraxial_properties(lens).limiting_surface, lens.stop_index());
  std::vector<double> sin2;
  for (const double d_mm : {8.0, 4.0}) {
    lens.set_stop_diameter_mm(d_mm);
    ASSERT_EQ(compute_paraxial_properties(lens).limiting_surface, lens.stop_index()) << d_mm << " mm";
    sin2.push_back(marginal_sin2(lens));
  }
  // The axial irradiance under a uniform radiance L is E = pi L sin^2(theta_marginal) (the
  // projected solid angle of the beam). Halving the stop quarters the area, and the real
  // beams follow: the obliquity of the wider cone and the pupil aberration nearly cancel
  // (the paraxial exit pupil alone would give 3.96).
  const double expected = sin2[0] / sin2[1];
  EXPECT_NEAR(expected, 4.0, 0.02);

  // furnace.gltf under --env 1: a white Lambertian sphere in a uniform environment, so the
  // scene radiance is 1 in every direction and the film irradiance depends only on the lens.
  // A 2 mm film diagonal keeps every pixel within 0.71 mm of the axis (the irradiance there is
  // the axial one to 1e-4: the field angle is under 1 degree).
  ASSERT_EQ(run("--lens lenses/dgauss.dat scenes/furnace.gltf --env 1 --film 36.36 --aperture 8,4 --film-diag 2 "
                "--resolution 16x16 --spp 64 --no-contact-sheet -o " + out("stop.exr")),
            0)
      << m_stderr;
  const auto [e8, se8] = mean_and_standard_error(read_image(out("stop_ap8.exr")));
  const auto [e4, se4] = mean_and_standard_error(read_image(out("stop_ap4.exr")));
  const double ratio = e8 / e4;
  // Noise: the relative standard errors of the two means add in quadrature; 4 standard errors
  // (one is 0.16 % of the ratio at these settings).
  const double sigma = ratio * std::hypot(se8 / e8, se4 / e4);
  EXPECT_NEAR(ratio, expected, 4 * sigma)
      << "E(8 mm) = " << e8 << " +- " << se8 << ", E(4 mm) = " << e4 << " +- " << se4;
  // The absolute values too, with L = 1.
  EXPECT_NEAR(e8, std::numbers::pi * sin2[0], 4 * se8);
  EXPECT_NEAR(e4, std::numbers::pi * sin2[1], 4 * se4);
  std::cout << "E(8 mm) / E(4 mm) = " << ratio << " +- " << sigma << " (marginal rays: " << expected << ")\n";
}

TEST_F(Experiment, AutofocusOnTheChartCentreGivesTheFocusOfItsDepth) {
  // The image centre of focus_chart.gltf is the 2 m target (on the axis, 2 m from the film).
  ASSERT_EQ(run("--lens lenses/dgauss.dat scenes/focus_chart.gltf --focus-on 16,16 --film-diag 10 "
                "--resolution 32x32 --spp 1 -o " + out("af.exr")),
            0)
      << m_stderr;
  const double predicted_mm = film_distance_for_focus(load_dgauss(36.36), 2.0);
  EXPECT_NEAR(read_float_attribute(out("af.exr"), "lensrender:film_distance_mm"), predicted_mm, 0.02);
}

TEST_F(Experiment, FocusAndFstopGridWritesOneImagePerPointWithItsValues) {
  // 3 focus distances x 2 f-numbers: 6 images (EXR only, the output has an extension) and
  // the contact sheet; each carries its focus distance, the film distance that focuses it,
  // its f-number and the stop diameter that gives it, and the series' one exposure scale.
  ASSERT_EQ(run("--lens lenses/dgauss.dat scenes/focus_chart.gltf --focus 1,2,4 --fstop 4,8 --resolution 8x8 --spp 1 "
                "-o " + out("grid.exr")),
            0)
      << m_stderr;
  std::vector<std::string> files;
  for (const auto& entry : fs::directory_iterator(m_dir))
    if (entry.path().filename() != "stderr.txt") files.push_back(entry.path().filename().string());
  std::sort(files.begin(), files.end());
  EXPECT_EQ(files, (std::vector<std::string>{"grid_focus1_f4.exr", "grid_focus1_f8.exr", "grid_focus2_f4.exr",
                                             "grid_focus2_f8.exr", "grid_focus4_f4.exr", "grid_focus4_f8.exr",
                                             "grid_sheet.png"}));
  LensSystem lens = load_dgauss(36.36);
  const float scale = read_float_attribute(out("grid_focus1_f4.exr"), "lensrender:exposure_scale");
  EXPECT_GT(scale, 0);
  for (const double focus_m : {1.0, 2.0, 4.0})
    for (const double n : {4.0, 8.0}) {
      std::ostringstream name;
      name << "grid_focus" << focus_m << "_f" << n << ".exr";
      const std::string path = out(name.str());
      lens.set_stop_diameter_mm(stop_diameter_for_f_number(lens, n));
      EXPECT_NEAR(read_float_attribute(path, "lensrender:focus_distance_m"), focus_m, 1e-4) << name.str();
      EXPECT_NEAR(read_float_attribute(path, "lensrender:film_distance_mm"), film_distance_for_focus(lens, focus_m),
                  1e-4)
          << name.str();
      EXPECT_NEAR(read_float_attribute(path, "lensrender:f_number"), n, 0.01 * n) << name.str();
      EXPECT_NEAR(read_float_attribute(path, "lensrender:stop_diameter_mm"), lens.stop_diameter_mm(), 1e-3)
          << name.str();
      EXPECT_EQ(read_float_attribute(path, "lensrender:exposure_scale"), scale) << name.str();
    }
}

TEST(LensCharts, CentreIrradianceOfTheVignettingChartIsThatOfTheMarginalCone) {
  // The relative-illumination chart (`lens plot --what vignetting`) normalises by its value at
  // the film centre, so that value must be right: there the beam is a cone of half angle
  // theta_marginal and E = pi sin^2(theta) per unit radiance. 160 x 160 rays as the chart uses;
  // a concentric grid put these 1 % low for the telephoto (its points lie on 80 rings, and a
  // circular pupil edge falls between them), and the chart rose to 1.01 off the centre.
  struct Case {
    const char* lens;
    double film_mm;
    double stop_mm;  // 0: fully open
  };
  for (const Case& c : {Case{"telephoto.250mm", 123.7439, 0}, Case{"dgauss.50mm", 36.36, 8}, Case{"fisheye.10mm", 23.192, 0}}) {
    LensSystem lens(load_lens_file(resolve_lens_path(c.lens)), c.film_mm);
    if (c.stop_mm > 0) lens.set_stop_diameter_mm(c.stop_mm);
    const RelativeIllumination ri = compute_relative_illumination(lens, 1.0, 2, 160);
    const double expected = std::numbers::pi * marginal_sin2(lens);
    EXPECT_NEAR(ri.irradiance[0], expected, 0.002 * expected) << c.lens;
  }
}

}  // namespace
}  // namespace lr
