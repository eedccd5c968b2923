// A hostile user at the command line (issue 14): the hardening lens files, outputs onto a
// FIFO, a symbolic link and device nodes (made in the test's folder, never the real /dev),
// unwritable outputs, nonsense option values and config files, series limits, focus at
// infinity. Every failure exits 2 naming what is wrong and leaves nothing behind.
#include <sys/stat.h>
#include <sys/sysmacros.h>

#include <chrono>
#include <cmath>

#include "cli/cli_support.h"

using namespace lr_cli_test;

namespace {

class CliHardening : public Cli {
 protected:
  mode_t file_type(const std::string& name) const {
    struct stat s {};
    if (::lstat((m_dir / name).c_str(), &s) != 0) return 0;
    return s.st_mode & S_IFMT;
  }
  // A character device node like /dev/null (1, 3) or /dev/full (1, 7) in the test's folder;
  // false when not allowed (only root may make device nodes).
  bool make_char_device(const std::string& name, unsigned minor) const {
    return ::mknod((m_dir / name).c_str(), S_IFCHR | 0666, makedev(1, minor)) == 0;
  }
};

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

TEST_F(CliHardening, HardeningLensFilesEndInAResultOrAMessage) {
  // The 10 s of the issue are for an idle machine in Release; the limit here only catches a
  // hang (this suite also runs under ASan on a shared machine). Each takes 1-2 s CPU.
  for (const auto& entry : fs::directory_iterator(kSourceDir + "/tests/data/hardening")) {
    if (entry.path().extension() != ".dat") continue;
    SCOPED_TRACE(entry.path().filename().string());
    const auto start = std::chrono::steady_clock::now();
    const RunResult r = run("lens info '" + entry.path().string() + "'", "timeout 120");
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    EXPECT_TRUE(r.exit_code == 0 || r.exit_code == 2) << r.exit_code << " " << r.err;
    if (r.exit_code == 2) {
      EXPECT_EQ(r.err.rfind("lensrender: ", 0), 0u) << r.err;
      EXPECT_TRUE(contains(r.err, entry.path().filename().string()) || contains(r.err, "--film")) << r.err;
    }
    EXPECT_FALSE(contains(r.err, "internal error")) << r.err;
    RecordProperty(entry.path().stem().string(), std::to_string(seconds));
  }
  // The BOM file loads (EFL 50.847 mm: the lensmaker's formula, tests/lens).
  const RunResult bom = run("lens info '" + kSourceDir + "/tests/data/hardening/singlet-bom-crlf.dat' --field-rays 0");
  EXPECT_EQ(bom.exit_code, 0) << bom.err;
  EXPECT_TRUE(contains(bom.out, "effective focal length     50.847 mm")) << bom.out;
  // The swapped-row fisheye also renders (it hung at 16 x 16 px).
  const RunResult render =
      run("--lens '" + kSourceDir + "/tests/data/hardening/hang-fisheye16-rows-swapped.dat' --resolution 16x16 --spp 1 "
          "--env 1 -q scene.gltf",
          "timeout 120");
  EXPECT_TRUE(render.exit_code == 0 || render.exit_code == 2) << render.err;
}

TEST_F(CliHardening, FocusAtInfinityAndFarAway) {
  const RunResult inf = run("lens focus dgauss --distance inf");
  EXPECT_EQ(inf.exit_code, 0) << inf.err;
  EXPECT_TRUE(contains(inf.out, "focus at infinity: film 36.106 mm")) << inf.out;
  const RunResult far = run("lens focus dgauss --distance 1e12");
  EXPECT_TRUE(contains(far.out, "film 36.106 mm")) << far.out;  // was 36.123
  const RunResult very_far = run("lens focus dgauss --distance 1e30");
  EXPECT_EQ(very_far.exit_code, 0) << very_far.err;  // was "closer than dgauss can focus"
  EXPECT_TRUE(contains(very_far.out, "film 36.106 mm")) << very_far.out;
}

TEST_F(CliHardening, OptionValuesThatMakeNoSense) {
  struct Case {
    const char* args;
    const char* message;
  };
  const Case cases[] = {
      {"--exposure nan", "--exposure: must be a number of EV from -50 to 50, got 'nan'"},
      {"--seed -1", "--seed: must be a whole number from 0 to 18446744073709551615, got '-1'"},
      {"--seed 1e23", "--seed: must be a whole number"},
      {"--film-diag 0", "--film-diag: must be a positive number of mm, got '0'"},
      {"--scene-scale inf", "--scene-scale: must be a positive number of metres, got 'inf'"},
      {"--film 36:36.01:1000000", "--film: a range of 1000000 values is more than a series may have (10000 images)"},
      {"--film 36:37:200 --aperture 1:2:100", "the series would have 20000 images or more; a series may have at most 10000"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.args);
    const RunResult r = run(std::string(c.args) + " scene.gltf" + kTiny);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_TRUE(contains(r.err, c.message)) << r.err;
    EXPECT_LT(r.err.size(), 300u) << "a message a person would write";
    EXPECT_TRUE(outputs().empty());
  }
}

TEST_F(CliHardening, MessagesCutAndEscapeWhatTheyEcho) {
  // A 1 MB value (through a config file: the command line takes at most 128 kB per
  // argument) and raw bytes with a terminal escape sequence.
  write_file(m_dir / "input_long.toml", "resolution = \"" + std::string(1 << 20, '9') + "\"\n");
  const RunResult long_value = run("--config input_long.toml scene.gltf --env 1");
  EXPECT_EQ(long_value.exit_code, 2);
  EXPECT_LT(long_value.err.size(), 400u) << long_value.err.substr(0, 400);
  EXPECT_TRUE(contains(long_value.err, "(1048576 bytes)")) << long_value.err.substr(0, 400);
  const RunResult binary = run("--resolution \"$(printf '\\033[2J\\001\\377')\" scene.gltf --env 1");
  EXPECT_EQ(binary.exit_code, 2);
  EXPECT_FALSE(contains(binary.err, "\x1b")) << "no raw escape reaches the terminal";
  EXPECT_FALSE(contains(binary.err, "\xff"));
  EXPECT_TRUE(contains(binary.err, "\\x1b[2J\\x01\\xff")) << binary.err;
}

TEST_F(CliHardening, ConfigFileTypesAreStrict) {
  write_file(m_dir / "input_array.toml", "spp = [1, 2]\n");
  const RunResult array = run("--config input_array.toml scene.gltf --env 1");
  EXPECT_EQ(array.exit_code, 2);
  EXPECT_TRUE(contains(array.err, "input_array.toml:1: spp: expected one value, found an array '[1, 2]'")) << array.err;
  write_file(m_dir / "input_flag.toml", "# comment\nquiet = \"yes\"\n");
  const RunResult flag = run("--config input_flag.toml scene.gltf --env 1");
  EXPECT_EQ(flag.exit_code, 2);
  EXPECT_TRUE(contains(flag.err, "input_flag.toml:2: quiet: expected true or false, found '\"yes\"'")) << flag.err;
  write_file(m_dir / "input_good.toml", "quiet = true\nspp = 1\nresolution = \"16x12\"\n");
  const RunResult good = run("--config input_good.toml scene.gltf --env 1");
  EXPECT_EQ(good.exit_code, 0) << good.err;
  EXPECT_TRUE(good.out.empty()) << "quiet = true took effect";
}

TEST_F(CliHardening, OutputsOntoAFifoAndALinkAreWrittenThrough) {
  ASSERT_EQ(::mkfifo((m_dir / "stats_fifo.json").c_str(), 0666), 0);
  // A reader for the FIFO (the writer's open blocks until one is there); `timeout` so that
  // a failing run cannot leave it waiting.
  const std::string reader = "cd '" + m_dir.string() + "' && (timeout 120 cat stats_fifo.json > fifo_copy.txt &)";
  ASSERT_EQ(std::system(reader.c_str()), 0);
  write_file(m_dir / "real.png", "old");
  fs::create_symlink("real.png", m_dir / "link.png");
  write_file(m_dir / "real_stats.json", "old");
  fs::create_symlink(m_dir / "real_stats.json", m_dir / "link_stats.json");
  const RunResult r = run("scene.gltf -o link.png --stats stats_fifo.json" + kTiny);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(file_type("stats_fifo.json"), mode_t(S_IFIFO)) << "the FIFO is still a FIFO";
  EXPECT_EQ(file_type("link.png"), mode_t(S_IFLNK)) << "the link is still a link";
  EXPECT_EQ(read_image(m_dir / "link.png").width, 32) << "the image went to the link's target";
  for (int i = 0; i < 100 && !contains(read_file(m_dir / "fifo_copy.txt"), "}"); ++i) ::usleep(50000);
  EXPECT_TRUE(contains(read_file(m_dir / "fifo_copy.txt"), "\"wall_s\"")) << "the stats went through the FIFO";
  const RunResult again = run("scene.gltf -o out.png --stats link_stats.json" + kTiny);
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(file_type("link_stats.json"), mode_t(S_IFLNK));
  EXPECT_TRUE(contains(read_file(m_dir / "real_stats.json"), "\"wall_s\""));
}

TEST_F(CliHardening, OutputsOntoDeviceNodesStayDevices) {
  if (!make_char_device("null_node.json", 3) || !make_char_device("full_node.png", 7))
    GTEST_SKIP() << "making device nodes needs root";
  // Like --stats /dev/null: written through, the node stays a device.
  const RunResult null_stats = run("scene.gltf -o out.png --stats null_node.json" + kTiny);
  EXPECT_EQ(null_stats.exit_code, 0) << null_stats.err;
  EXPECT_EQ(file_type("null_node.json"), mode_t(S_IFCHR));
  // Like -o /dev/full.png: the full device refuses the bytes; exit 2 naming the path and
  // saying why, the node still a device, nothing else left.
  fs::remove(m_dir / "out.png");
  const RunResult full = run("scene.gltf -o full_node.png" + kTiny);
  EXPECT_EQ(full.exit_code, 2) << full.err;
  EXPECT_TRUE(contains(full.err, "full_node.png")) << full.err;
  EXPECT_TRUE(contains(full.err, "disk is full")) << full.err;
  EXPECT_EQ(file_type("full_node.png"), mode_t(S_IFCHR));
  EXPECT_TRUE(outputs().empty());
}

TEST_F(CliHardening, UnwritableOutputsExitTwoBeforeRendering) {
  write_file(m_dir / "input_file", "a regular file, not a folder");
  struct Case {
    std::string args, path;
  };
  const Case cases[] = {
      {"-o input_file/out.png", "input_file/out.png"},
      {"-o out.png --stats input_file/stats.json", "input_file/stats.json"},
      {"-o out.png --dump-rays input_file/rays.csv", "input_file/rays.csv"},
      // /proc takes no new files: a read-only place, also for root.
      {"-o out.png --stats /proc/lensrender_stats.json", "/proc/lensrender_stats.json"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.args);
    const auto start = std::chrono::steady_clock::now();
    // 4096 spp at 640 x 426 would render for minutes: the check comes first.
    const RunResult r = run("scene.gltf --env 1 --spp 4096 " + c.args, "timeout 120");
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_TRUE(contains(r.err, c.path)) << r.err;
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 60.0);
    EXPECT_TRUE(outputs().empty()) << outputs().front();
  }
  if (::geteuid() != 0) {  // root writes into folders without write permission
    fs::create_directory(m_dir / "readonly");
    fs::permissions(m_dir / "readonly", fs::perms::owner_read | fs::perms::owner_exec);
    const RunResult r = run("scene.gltf --env 1 -o readonly/out.png");
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_TRUE(contains(r.err, "readonly/out.png")) << r.err;
    fs::permissions(m_dir / "readonly", fs::perms::owner_all);
  }
}

TEST_F(CliHardening, FocusInfinityRendersAtTheInfinityFilmDistance) {
  const RunResult r = run("scene.gltf --focus inf -o inf.exr" + kTiny);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const ReadImage img = read_image(m_dir / "inf.exr");
  EXPECT_NEAR(img.attr("lensrender:film_distance_mm"), 36.106, 5e-4);
  EXPECT_TRUE(std::isinf(img.attr("lensrender:focus_distance_m")));
  // Far but finite: the metadata gives the focus asked for (the film distance cannot
  // resolve 1e15 m from infinity, so it is not recomputed from it).
  const RunResult far = run("scene.gltf --focus 1e15 -o far.exr" + kTiny);
  ASSERT_EQ(far.exit_code, 0) << far.err;
  const ReadImage far_img = read_image(m_dir / "far.exr");
  EXPECT_NEAR(far_img.attr("lensrender:film_distance_mm"), 36.106, 5e-4);
  EXPECT_FLOAT_EQ(far_img.attr("lensrender:focus_distance_m"), 1e15f);
  const RunResult series = run("scene.gltf --focus 10,inf -o s.exr --no-contact-sheet" + kTiny);
  ASSERT_EQ(series.exit_code, 0) << series.err;
  EXPECT_TRUE(fs::exists(m_dir / "s_focusinf.exr")) << series.out;
}

// Lens input (issues 25 and 27): reader warnings reach the user, a comment that is not
// UTF-8 still converts, and a file past the surface limit is refused at once.
TEST_F(CliHardening, UnknownZemaxSurfaceKeywordIsAWarningAndTheGlassIsRead) {
  std::string text = read_file(m_dir / "lenses" / "zemax" / "lens1.zmx");
  text.insert(text.find("  GLAS N-SK16"), "  ZZZZ 0\n");
  write_file(m_dir / "unknown.zmx", text);
  const RunResult r = run("lens info unknown.zmx --json");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(contains(r.err, "warning: unknown.zmx:24:3: SURF 1: unknown keyword 'ZZZZ' ignored")) << r.err;
  EXPECT_TRUE(contains(r.out, "1.6207")) << "N-SK16 behind SURF 1, not air";
}

TEST_F(CliHardening, Latin1CommentConvertsToUtf8Json) {
  write_file(m_dir / "latin1.dat", "# caf\xE9\n0 2 0 10\n50 5 1.5 20\n-50 0 1 20\n");
  const RunResult r = run("lens convert latin1.dat -o latin1.json");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(contains(read_file(m_dir / "latin1.json"), " caf\xC3\xA9")) << "U+00E9 as UTF-8";
}

TEST_F(CliHardening, TenThousandSurfacesAreRefusedAtOnce) {
  std::string table = "0 1 0 10\n";
  for (int i = 1; i < 10000; ++i) table += i % 2 ? "1e6 1 1.5 10\n" : "1e6 1 1 10\n";
  write_file(m_dir / "long.dat", table);
  const RunResult r = run("lens info long.dat", "timeout 60");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(contains(r.err, "long.dat:129:1: more than 128 surfaces")) << r.err;
}

// Issue 27: a diverging Zemax singlet (its last DISZ, the virtual image distance, negative)
// loads, and `lens info` shows its first-order data: a negative EFL (the thick-lens
// lensmaker's formula gives -20.34 mm for R1 = -20, R2 = 20 mm, 2 mm of n 1.5), no colour
// errors and no field survey, since no object is in focus.
TEST_F(CliHardening, DivergingSingletShowsItsNegativeFocalLength) {
  write_file(m_dir / "neg.zmx",
             "MODE SEQ\nUNIT MM\nENPD 4\nFTYP 0 0 1 1 0 0 0\nYFLN 0\nSURF 0\n  DISZ INFINITY\nSURF 1\n  STOP\n"
             "  CURV -0.05\n  DISZ 2\n  GLAS ___BLANK 1 0 1.5 60\nSURF 2\n  CURV 0.05\n  DISZ -6.56\nSURF 3\n  DISZ 0\n");
  const RunResult r = run("lens info neg.zmx --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const double n = 1.5, r1 = -20, r2 = 20, d = 2;
  const double f = 1 / ((n - 1) * (1 / r1 - 1 / r2 + (n - 1) * d / (n * r1 * r2)));
  const size_t at = r.out.find("\"efl_mm\": ");
  ASSERT_NE(at, std::string::npos) << r.out;
  EXPECT_NEAR(std::stod(r.out.substr(at + 10)), f, 1e-6);
  EXPECT_TRUE(contains(r.out, "\"axial_color_mm\": null")) << r.out;
  const RunResult text = run("lens info neg.zmx");
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_TRUE(contains(text.out, "a diverging lens forms no real image")) << text.out;
}

}  // namespace
