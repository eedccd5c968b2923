// Runs the built `lensrender` on tiny scenes written by the test (32x24 px, 1-2 spp):
// the usage line, `render`, --help, exit codes, no output left behind, --stats, sweeps
// with their metadata (read back with OpenImageIO), bad sweep specs, config files, autofocus.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <OpenImageIO/imageio.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <numbers>
#include <sstream>
#include <iterator>
#include <string>
#include <vector>

#include "cli/cli_support.h"
#include "lens_files/lens_file.h"
#include "optics/lens_analysis.h"

namespace fs = std::filesystem;
using namespace lr_cli_test;

namespace {

TEST_F(Cli, UsageLineWorksAsWritten) {
  const RunResult r = run("--lens lenses/dgauss.dat --film 36.36 scene.gltf" + kTiny);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(outputs(), (std::vector<std::string>{"out/scene.exr", "out/scene.png"}));
  const ReadImage exr = read_image(m_dir / "out/scene.exr");
  EXPECT_EQ(exr.width, 32);
  EXPECT_EQ(exr.height, 24);
  EXPECT_NEAR(exr.attr("lensrender:film_distance_mm"), 36.36, 1e-5);
  EXPECT_EQ(exr.str("lensrender:lens_name"), "dgauss");
  EXPECT_EQ(exr.str("lensrender:camera_model"), "realistic");
  EXPECT_EQ(exr.spec->get_int_attribute("lensrender:spp"), 2);
  EXPECT_FALSE(exr.str("lensrender:version").empty());
  // The final line: wall time, samples/s, Mrays/s, lens survival.
  EXPECT_NE(r.out.find("samples/s"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Mrays/s"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("lens survival"), std::string::npos) << r.out;
}

TEST_F(Cli, RenderSubcommandIsTheSameCommand) {
  // Also: the same seed gives the same pixels on 1 and 2 threads.
  ASSERT_EQ(run("--lens dgauss --film 36.36 -o a --threads 1 scene.gltf" + kTiny).exit_code, 0);
  const RunResult r = run("render --lens dgauss --film 36.36 -o b --threads 2 scene.gltf" + kTiny);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_image(m_dir / "a.exr").pixels, read_image(m_dir / "b.exr").pixels);
}

TEST_F(Cli, ExtensionPicksTheFormatAndRayDumpAndNamedCamera) {
  RunResult r = run("--camera cam -o pic.tif --dump-rays rays.csv --dump-rays-points 2 --dump-rays-per-point 3 scene.gltf" + kTiny);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(outputs(), (std::vector<std::string>{"pic.tif", "rays.csv"}));
  EXPECT_EQ(read_image(m_dir / "pic.tif").width, 32);
  EXPECT_EQ(read_file(m_dir / "rays.csv").rfind("ray_id,", 0), 0u);
  // The same view from --look-from/--look-at (the scene camera sits at the origin looking down -Z).
  r = run("--look-from 0,0,0 --look-at 0,0,-1 -o look.exr scene.gltf" + kTiny);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_image(m_dir / "look.exr").pixels, read_image(m_dir / "pic.tif").pixels);
}

TEST_F(Cli, HelpListsEveryOptionWithUnits) {
  const RunResult r = run("--help");
  ASSERT_EQ(r.exit_code, 0);
  for (const char* text : {"--film", "[mm]", "--focus", "[m]", "--aperture", "--fstop", "--resolution", "[px]",
                           "--exposure", "[EV]", "--film-diag", "--scene-scale", "--env", "--camera-model", "--stats",
                           "--config", "--lens-sampling", "--focus-on", "43.27", "dgauss"})
    EXPECT_NE(r.out.find(text), std::string::npos) << text;
  EXPECT_NE(run("render --help").out.find("[mm]"), std::string::npos);
}

TEST_F(Cli, BadInputExitsTwoNamingTheOptionAndLeavesNothing) {
  struct Case {
    std::string args, expect;
  };
  write_file(m_dir / "input_bad.dat", "# bad lens\n  35.0  2.0  1.6\n  0  2.0  0  10\n");
  const Case cases[] = {
      {"--bogus scene.gltf", "--bogus"},
      {"--spp 0 scene.gltf", "--spp"},
      {"--resolution 32 scene.gltf", "--resolution"},
      {"--film 36.36 --focus 2 scene.gltf", "--f"},
      {"missing.gltf", "missing.gltf"},
      {"--lens nosuchlens scene.gltf", "--lens"},
      {"--lens input_bad.dat scene.gltf", "input_bad.dat:2"},
      {"--aperture 99 scene.gltf", "--aperture"},
      {"--fstop 0.5 scene.gltf", "--fstop"},
      {"--focus-on 40,3 scene.gltf", "--focus-on"},
      {"--camera nocam scene.gltf", "--camera"},
      {"--env nosuch.hdr scene.gltf", "--env"},
      {"", "scene"},
  };
  for (const Case& c : cases) {
    // The case's options come last, so they win over the tiny defaults (last value wins).
    const RunResult r = run(kTiny + c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << c.args << " printed: " << r.err;
    EXPECT_EQ(outputs(), std::vector<std::string>{}) << c.args;
  }
}

TEST_F(Cli, NeverOverwritesAnInput) {
  // A 4x2 lat-long environment image, radiance 1.
  {
    auto out = OIIO::ImageOutput::create("input_env.hdr");
    ASSERT_TRUE(out);
    const std::vector<float> ones(4 * 2 * 3, 1.0f);
    ASSERT_TRUE(out->open((m_dir / "input_env.hdr").string(), OIIO::ImageSpec(4, 2, 3, OIIO::TypeDesc::FLOAT)));
    ASSERT_TRUE(out->write_image(OIIO::TypeDesc::FLOAT, ones.data()));
    ASSERT_TRUE(out->close());
  }
  const std::string scene_before = read_file(m_dir / "scene.gltf");
  const std::string env_before = read_file(m_dir / "input_env.hdr");
  RunResult r = run("--stats scene.gltf scene.gltf --resolution 32x24 --env 1");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--stats"), std::string::npos) << r.err;
  r = run("-o ./input_env.hdr --env input_env.hdr scene.gltf --resolution 32x24");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--output"), std::string::npos) << r.err;
  r = run("-o same.png --stats same.png scene.gltf" + kTiny);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("twice"), std::string::npos) << r.err;
  EXPECT_EQ(read_file(m_dir / "scene.gltf"), scene_before);
  EXPECT_EQ(read_file(m_dir / "input_env.hdr"), env_before);
  EXPECT_EQ(outputs(), std::vector<std::string>{});
}

TEST_F(Cli, StatsFileHasTheDocumentedKeys) {
  const RunResult r = run("--film 36.36 --stats run.json -q scene.gltf" + kTiny);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "");  // --quiet: no summary line
  const std::string json = read_file(m_dir / "run.json");
  for (const char* key : {"wall_s", "render_s", "samples_per_s", "rays_per_s", "lens_survival", "nonfinite_samples",
                          "lens_survival_center", "lens_survival_50", "lens_survival_100", "camera_samples"})
    EXPECT_NE(json.find("\"" + std::string(key) + "\":"), std::string::npos) << key;
  // 32 x 24 pixels x 2 samples.
  EXPECT_NE(json.find("\"camera_samples\": 1536,"), std::string::npos) << json;
}

// Issue 22: the start-up figures. CPU time before main is part of the process's CPU time;
// the first render starts after main and before the run ends; both resident sets are those
// of a live process.
TEST_F(Cli, StatsFileReportsTheStartUp) {
  const RunResult r = run("--film 36.36 --stats run.json -q scene.gltf" + kTiny);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json stats = nlohmann::json::parse(read_file(m_dir / "run.json"));
  const double before_main = stats.at("cpu_s_before_main"), cpu = stats.at("cpu_s");
  EXPECT_GT(before_main, 0);
  EXPECT_LT(before_main, cpu);
  const double first_render = stats.at("first_render_start_s"), wall = stats.at("wall_s");
  EXPECT_GT(first_render, 0);
  EXPECT_LT(first_render, wall);
  EXPECT_GT(double(stats.at("rss_mb_at_main")), 0);
  EXPECT_GE(double(stats.at("rss_mb_before_scene")), 0.5 * double(stats.at("rss_mb_at_main")));
}

TEST_F(Cli, SweepWritesTheGridWithMetadataAndOneExposure) {
  // --exposure -2 keeps the open images' PNG below clipping.
  const RunResult r = run("--film 36.2,36.5 --aperture 17.1,8.55 -o out/s --exposure -2 scene.gltf" + kTiny);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<std::string> expected = {
      "out/s_film36.2_ap17.1.exr", "out/s_film36.2_ap17.1.png", "out/s_film36.2_ap8.55.exr",
      "out/s_film36.2_ap8.55.png", "out/s_film36.5_ap17.1.exr", "out/s_film36.5_ap17.1.png",
      "out/s_film36.5_ap8.55.exr", "out/s_film36.5_ap8.55.png", "out/s_sheet.png"};
  EXPECT_EQ(outputs(), expected);
  float scale = NAN;
  for (const double film : {36.2, 36.5})
    for (const double ap : {17.1, 8.55}) {
      std::ostringstream name;
      name << "out/s_film" << film << "_ap" << ap << ".exr";
      const ReadImage img = read_image(m_dir / name.str());
      EXPECT_NEAR(img.attr("lensrender:film_distance_mm"), film, 1e-5) << name.str();
      EXPECT_NEAR(img.attr("lensrender:stop_diameter_mm"), ap, 1e-5) << name.str();
      if (std::isnan(scale)) scale = img.attr("lensrender:exposure_scale");
      EXPECT_EQ(img.attr("lensrender:exposure_scale"), scale);
    }
  // Stopping down by half halves the f-number's denominator: N doubles.
  const float n_open = read_image(m_dir / "out/s_film36.2_ap17.1.exr").attr("lensrender:f_number");
  const float n_half = read_image(m_dir / "out/s_film36.2_ap8.55.exr").attr("lensrender:f_number");
  EXPECT_NEAR(n_half / n_open, 2.0, 1e-3);
  // One exposure for the series: halving the stop diameter quarters the on-axis irradiance
  // of this uniformly bright plane (the stop limits the axial beam), in the EXR and the PNG.
  // Mean of the central 16 x 12 pixels (away from the field edge, where the rims vignette
  // the open lens), sRGB decoded (IEC 61966-2-1).
  auto mean_linear = [](const ReadImage& png) {
    double sum = 0;
    for (int y = 6; y < 18; ++y)
      for (int x = 8; x < 24; ++x) {
        const double v = png.pixels[(size_t(y) * size_t(png.width) + size_t(x)) * size_t(png.channels)];
        sum += v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4);
      }
    return sum / (16 * 12);
  };
  const double open_exr = read_image(m_dir / "out/s_film36.2_ap17.1.exr").centre();
  const double half_exr = read_image(m_dir / "out/s_film36.2_ap8.55.exr").centre();
  EXPECT_NEAR(open_exr / half_exr, 4.0, 0.6);
  EXPECT_NEAR(mean_linear(read_image(m_dir / "out/s_film36.2_ap17.1.png")) /
                  mean_linear(read_image(m_dir / "out/s_film36.2_ap8.55.png")),
              4.0, 0.8);
  const ReadImage sheet = read_image(m_dir / "out/s_sheet.png");
  EXPECT_GT(sheet.width, 2 * 32);
  EXPECT_GT(sheet.height, 2 * 24);
}

TEST_F(Cli, RangeSweepAndFstopSweep) {
  RunResult r = run("--film 36.0:36.8:3 -o f.exr scene.gltf" + kTiny);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(outputs(), (std::vector<std::string>{"f_film36.4.exr", "f_film36.8.exr", "f_film36.exr", "f_sheet.png"}));
  r = run("--fstop 4,8 --film 36.36 -o n.exr --no-contact-sheet scene.gltf" + kTiny);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NEAR(read_image(m_dir / "n_f4.exr").attr("lensrender:f_number"), 4.0, 0.02);
  EXPECT_NEAR(read_image(m_dir / "n_f8.exr").attr("lensrender:f_number"), 8.0, 0.04);
  EXPECT_FALSE(fs::exists(m_dir / "n_sheet.png"));
}

TEST_F(Cli, BadSweepSpecsFailNamingTheOption) {
  const std::pair<std::string, std::string> cases[] = {
      {"--film ''", "--film"},            // empty
      {"--focus 2:1:4", "--focus"},       // reversed
      {"--aperture 8,x", "--aperture"},   // non-numeric
      {"--fstop 2:8:0", "--fstop"},       // zero count
  };
  for (const auto& [args, option] : cases) {
    const RunResult r = run(args + " scene.gltf" + kTiny);
    EXPECT_EQ(r.exit_code, 2) << args;
    EXPECT_NE(r.err.find(option + ":"), std::string::npos) << args << " printed: " << r.err;
    EXPECT_EQ(outputs(), std::vector<std::string>{}) << args;
  }
}

TEST_F(Cli, ConfigFileSetsOptionsAndTheCommandLineWins) {
  write_file(m_dir / "input_run.toml", "spp = 1\nresolution = \"16x8\"\nfilm = \"36.3\"\nenv = \"1\"\noutput = \"cfg\"\n");
  RunResult r = run("--config input_run.toml scene.gltf");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ReadImage img = read_image(m_dir / "cfg.exr");
  EXPECT_EQ(img.width, 16);
  EXPECT_EQ(img.height, 8);
  EXPECT_EQ(img.spec->get_int_attribute("lensrender:spp"), 1);
  EXPECT_NEAR(img.attr("lensrender:film_distance_mm"), 36.3, 1e-5);
  r = run("--config input_run.toml --spp 2 scene.gltf");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_image(m_dir / "cfg.exr").spec->get_int_attribute("lensrender:spp"), 2);
  // An unknown key is an error that names it.
  write_file(m_dir / "input_bad.toml", "spp = 1\nsamples = 4\n");
  fs::remove_all(m_dir / "cfg.exr");
  fs::remove_all(m_dir / "cfg.png");
  r = run("--config input_bad.toml scene.gltf" + kTiny);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("samples"), std::string::npos) << r.err;
  EXPECT_EQ(outputs(), std::vector<std::string>{});
}

TEST_F(Cli, AutofocusFindsTheFilmDistanceForThePlaneDepth) {
  // The plane is perpendicular to the axis 3 m from the film plane: any ray from the film
  // meets it at an axial depth of 3 m, whichever pixel.
  const RunResult r = run("--focus-on 20,9 --lens dgauss -o af.exr scene.gltf" + kTiny);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  lr::LensSystem lens(lr::load_lens_file(kLens), 36.0);
  const double expected_mm = lr::film_distance_for_focus(lens, 3.0);
  EXPECT_NEAR(read_image(m_dir / "af.exr").attr("lensrender:film_distance_mm"), expected_mm, 0.02);
  // Paraxial check, independent of the lens library's focusing: 1/f = 1/s + 1/s' about the
  // principal planes puts the 3 m focus beyond the infinity film distance by f^2 / (s - f)
  // roughly (Newton's equation), 0.9 mm for f = 50.4 mm.
  const lr::ParaxialProperties p = lr::compute_paraxial_properties(lens);
  const double newton_mm = p.efl_mm * p.efl_mm / (3000.0 - 2 * p.efl_mm);
  EXPECT_NEAR(expected_mm - p.bfd_mm, newton_mm, 0.1);
}

TEST_F(Cli, DefaultExposureBringsAWhiteSurfaceNearOne) {
  // Uniform radiance 1 on a white Lambertian plane: it reflects radiance 1. Through the
  // pinhole the film value is that radiance; through the lens, fully open, it is the
  // irradiance ~ pi / (4 N^2), which the default PNG scale 4 N^2 / pi brings back near 1.
  RunResult r = run("--camera-model pinhole -o pin scene.gltf" + kTiny);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NEAR(read_image(m_dir / "pin.exr").centre(), 1.0, 0.1);
  EXPECT_NEAR(read_image(m_dir / "pin.png").centre(), 1.0, 0.06);
  r = run("-o real --spp 4 scene.gltf" + kTiny);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  lr::LensSystem lens(lr::load_lens_file(kLens), 36.0);
  const double n = lr::compute_paraxial_properties(lens).f_number_open;
  EXPECT_NEAR(read_image(m_dir / "real.exr").centre() * 4 * n * n / std::numbers::pi, 1.0, 0.15);
  // --exposure -1 halves the PNG scale.
  r = run("-o dark --spp 4 --exposure -1 scene.gltf" + kTiny);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NEAR(read_image(m_dir / "dark.exr").attr("lensrender:exposure_scale") * 2,
              read_image(m_dir / "real.exr").attr("lensrender:exposure_scale"), 1e-4);
}

// --dispersion (issue 9): a patent lens disperses by default; `off` renders bit for bit what
// the same rows render without their Abbe numbers (the image before dispersion existed); `on`
// with a lens without dispersion data is an error.
TEST_F(Cli, DispersionOffIsTheLensWithoutAbbeNumbersBitForBit) {
  const std::string patent = "lenses/patents/1953-angenieux-double-gauss-us2701982.dat";
  // The same file without its fifth column.
  std::istringstream in(read_file(kSourceDir + "/" + patent));
  std::string line, stripped;
  while (std::getline(in, line)) {
    std::istringstream words(line);
    std::vector<std::string> w{std::istream_iterator<std::string>(words), {}};
    if (!w.empty() && w[0][0] != '#' && w.size() == 5) line = w[0] + " " + w[1] + " " + w[2] + " " + w[3];
    stripped += line + "\n";
  }
  write_file(m_dir / "input_no_vd.dat", stripped);
  const std::string common = " --film 56 --look-from 0,0,0 --look-at 0,0,-1 scene.gltf" + kTiny;
  ASSERT_EQ(run("--lens input_no_vd.dat -o plain" + common).exit_code, 0);
  RunResult r = run("--lens " + patent + " --dispersion off -o off" + common);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = run("--lens patents/1953-angenieux-double-gauss-us2701982 -o spectral" + common);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_image(m_dir / "off.exr").pixels, read_image(m_dir / "plain.exr").pixels);
  EXPECT_NE(read_image(m_dir / "spectral.exr").pixels, read_image(m_dir / "plain.exr").pixels);
  EXPECT_EQ(read_image(m_dir / "spectral.exr").str("lensrender:dispersion"), "on");
  EXPECT_EQ(read_image(m_dir / "off.exr").str("lensrender:dispersion"), "off");

  r = run("--lens dgauss --dispersion on -o x scene.gltf" + kTiny);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--dispersion: dgauss has no dispersion data"), std::string::npos) << r.err;
  EXPECT_TRUE(outputs().size() == 6u) << "nothing written for the failed run";
  r = run("--dispersion maybe scene.gltf" + kTiny);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(run("--help").out.find("--dispersion"), std::string::npos);
}

TEST_F(Cli, ZemaxLensPutsTheFilmAtItsImageSurfaceUnlessToldOtherwise) {
  // lenses/zemax/lens1.zmx: the last lens surface's DISZ (to the image surface) is 18.66008 mm
  // (a few tenths from the 10 m focus the renderer defaults to otherwise).
  // Rear-element sampling: the film distance is the point, and lens1's catalogue glasses would
  // otherwise build three wavelength bands of pupil tables per render (slow under ASan).
  const std::string lens = " --lens-sampling rear --lens " + kSourceDir + "/lenses/zemax/lens1.zmx";
  const std::string text = read_file(kSourceDir + "/lenses/zemax/lens1.zmx");
  ASSERT_NE(text.find("DISZ 18.660079956054688"), std::string::npos);
  RunResult r = run("-o z.exr" + lens + " scene.gltf" + kTiny);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NEAR(read_image(m_dir / "z.exr").attr("lensrender:film_distance_mm"), 18.660079956054688, 1e-5);
  r = run("-o f.exr --film 18.9" + lens + " scene.gltf" + kTiny);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NEAR(read_image(m_dir / "f.exr").attr("lensrender:film_distance_mm"), 18.9, 1e-5);
  r = run("-o d.exr --focus 10" + lens + " scene.gltf" + kTiny);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  lr::LensSystem system(lr::load_lens_file(kSourceDir + "/lenses/zemax/lens1.zmx"), 18.0);
  EXPECT_NEAR(read_image(m_dir / "d.exr").attr("lensrender:film_distance_mm"), lr::film_distance_for_focus(system, 10.0),
              1e-5);
  // The lens tools too.
  r = run("lens info " + kSourceDir + "/lenses/zemax/lens1.zmx --field-rays 0");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("at film 18.660 mm"), std::string::npos) << r.out;
}

}  // namespace

// --- the iris (issue 11) ---

void write_grey_png(const fs::path& path, int w, int h, float value, OIIO::TypeDesc depth = OIIO::TypeDesc::UINT8) {
  auto out = OIIO::ImageOutput::create(path.string());
  ASSERT_TRUE(out);
  const OIIO::ImageSpec spec(w, h, 1, depth);
  ASSERT_TRUE(out->open(path.string(), spec));
  std::vector<float> pixels(size_t(w) * size_t(h), value);
  ASSERT_TRUE(out->write_image(OIIO::TypeDesc::FLOAT, pixels.data()));
  out->close();
}

TEST_F(Cli, IrisBadInputExitsTwoNamingTheOption) {
  write_grey_png(m_dir / "input_zero.png", 8, 8, 0.0f);
  write_file(m_dir / "input_garbage.png", "not a png at all");
  const std::pair<std::string, std::string> cases[] = {
      {"--blades 2", "--blades: "},
      {"--blades -1", "--blades: "},
      {"--blades 5.5", "--blades: "},
      {"--blades 6,2", "--blades: "},
      {"--blades 6 --blade-curvature 1.2", "--blade-curvature: "},
      {"--blades 6 --blade-curvature -0.1", "--blade-curvature: "},
      {"--blades 6 --blade-curvature 0,1.5", "--blade-curvature: "},
      {"--blade-rotation 10", "--blade-rotation: "},
      {"--blade-curvature 0.5", "--blade-curvature: "},
      {"--aperture-mask missing.png", "--aperture-mask: "},
      {"--aperture-mask input_zero.png", "--aperture-mask: input_zero.png"},
      {"--aperture-mask input_garbage.png", "--aperture-mask: "},
      {"--aperture-mask hexagon", "--aperture-mask: "},
  };
  for (const auto& [args, expect] : cases) {
    const RunResult r = run(args + " scene.gltf" + kTiny);
    EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.err;
    EXPECT_NE(r.err.find(expect), std::string::npos) << args << " printed: " << r.err;
    EXPECT_EQ(outputs(), std::vector<std::string>{}) << args;
  }
  for (const char* args : {"lens info dgauss --blades 2", "lens info dgauss --blades 6 --blade-curvature 2",
                           "lens draw dgauss --aperture-mask input_zero.png -o input_x.svg"}) {
    const RunResult r = run(args);
    EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.err;
    EXPECT_NE(r.err.find(std::string(args).find("mask") != std::string::npos ? "--aperture-mask: " : "--blade"),
              std::string::npos)
        << r.err;
  }
}

// A mask file's values are transmissions whatever its depth: 8-bit 255 = clear (the same
// image as without a mask), a float EXR of 0.5 halves every pixel, 16-bit 16384 = 16384/65535.
TEST_F(Cli, MaskFilesOfAnyDepthScaleTheImageByTheirTransmission) {
  write_grey_png(m_dir / "input_clear.png", 8, 8, 1.0f);
  write_grey_png(m_dir / "input_half.exr", 16, 16, 0.5f, OIIO::TypeDesc::FLOAT);
  write_grey_png(m_dir / "input_quarter.png", 4, 4, 16384.0f / 65535.0f, OIIO::TypeDesc::UINT16);
  const std::string common = "--fstop 4 --blades 6 scene.gltf" + kTiny + " --no-contact-sheet -o ";
  for (const char* name : {"none", "clear", "half", "quarter"}) {
    const std::string mask = std::string(name) == "none" ? "" : " --aperture-mask input_" + std::string(name) +
                                                                    (std::string(name) == "half" ? ".exr" : ".png");
    const RunResult r = run(common + "out/" + name + ".exr" + mask);
    ASSERT_EQ(r.exit_code, 0) << name << "\n" << r.err;
  }
  const ReadImage none = read_image(m_dir / "out/none.exr");
  EXPECT_EQ(read_image(m_dir / "out/clear.exr").pixels, none.pixels);
  const ReadImage half = read_image(m_dir / "out/half.exr"), quarter = read_image(m_dir / "out/quarter.exr");
  ASSERT_EQ(half.pixels.size(), none.pixels.size());
  ASSERT_EQ(quarter.pixels.size(), none.pixels.size());
  double lit = 0;
  for (size_t i = 0; i < none.pixels.size(); ++i) {
    lit += none.pixels[i];
    EXPECT_NEAR(half.pixels[i], 0.5 * none.pixels[i], 1e-6 * none.pixels[i] + 1e-9) << i;
    EXPECT_NEAR(quarter.pixels[i], 16384.0 / 65535.0 * none.pixels[i], 1e-6 * none.pixels[i] + 1e-9) << i;
  }
  EXPECT_GT(lit, 0);
}

TEST_F(Cli, BladeSeriesWritesOneImagePerIrisWithMetadata) {
  const RunResult r = run("--fstop 5.6 --blades 5,6 --blade-rotation 0:30:2 --blade-curvature 0.25 -o out/b scene.gltf" +
                          kTiny + " --no-contact-sheet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<std::string> expected = {"out/b_blades5_rot0.exr",  "out/b_blades5_rot0.png",  "out/b_blades5_rot30.exr",
                                             "out/b_blades5_rot30.png", "out/b_blades6_rot0.exr",  "out/b_blades6_rot0.png",
                                             "out/b_blades6_rot30.exr", "out/b_blades6_rot30.png"};
  EXPECT_EQ(outputs(), expected);
  const ReadImage img = read_image(m_dir / "out/b_blades6_rot30.exr");
  EXPECT_EQ(img.spec->get_int_attribute("lensrender:iris_blades"), 6);
  EXPECT_FLOAT_EQ(img.attr("lensrender:iris_rotation_deg"), 30.0f);
  EXPECT_FLOAT_EQ(img.attr("lensrender:iris_curvature"), 0.25f);
  // The iris has the circle's area: the uniformly lit plane is as bright as without blades
  // (2 spp: a loose check; tests/render checks exposure against the area ratio).
  EXPECT_NEAR(img.attr("lensrender:f_number"), 5.6, 0.03);
}

// Two swept axes lay the sheet out as a grid (rows: the outer axis) also when a third
// option is given one value: 5,6,7 blades x 2 curvatures at f/5.6 is 2 columns wide, as
// without --fstop (not ceil(sqrt(6)) = 3).
TEST_F(Cli, SheetOfTwoSweptAxesIsAGridBesideASingleValue) {
  const std::string series = " --blades 5,6,7 --blade-curvature 0,0.5 scene.gltf" + kTiny;
  ASSERT_EQ(run("-o out/a" + series).exit_code, 0);
  ASSERT_EQ(run("--fstop 5.6 -o out/b" + series).exit_code, 0);
  const ReadImage a = read_image(m_dir / "out/a_sheet.png"), b = read_image(m_dir / "out/b_sheet.png");
  // The labels (wider than the 32 px thumbnails) set the cells' width: 2 columns of about
  // 180 px each, 3 rows of about 60.
  EXPECT_EQ(a.height, b.height);
  EXPECT_LT(b.width, 1.2 * a.width) << a.width << " x " << a.height << " vs " << b.width << " x " << b.height;
}

TEST_F(Cli, LensInfoShowsTheIrisAndItsEquivalentDiameter) {
  const RunResult r = run("lens info dgauss --aperture 8 --blades 6 --blade-rotation 15 --aperture-mask star --field-rays 0");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* text : {"6 blades, rotation 15.00 deg", "equivalent diameter 8.000 mm", "aperture mask", "star"})
    EXPECT_NE(r.out.find(text), std::string::npos) << text << "\n" << r.out;
  const RunResult j = run("lens info dgauss --aperture 8 --blades 6 --field-rays 0 --json");
  ASSERT_EQ(j.exit_code, 0) << j.err;
  EXPECT_NE(j.out.find("\"iris\": {"), std::string::npos) << j.out;
  EXPECT_NE(j.out.find("\"equivalent_diameter_mm\": 8"), std::string::npos) << j.out;
}
