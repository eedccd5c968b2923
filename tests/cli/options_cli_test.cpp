// The smaller edge cases of options and configs (issue 27): each exits 2 with the message it
// must print, before rendering, and leaves nothing behind.
#include <sys/stat.h>

#include <chrono>

#include "cli/cli_support.h"

using namespace lr_cli_test;

namespace {

// ASan reserves terabytes of address space for its shadow memory: such a binary cannot run
// under `ulimit -v` at all.
#if defined(__SANITIZE_ADDRESS__)
constexpr bool kAddressSanitizer = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kAddressSanitizer = true;
#else
constexpr bool kAddressSanitizer = false;
#endif
#else
constexpr bool kAddressSanitizer = false;
#endif

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

struct Case {
  std::string args;
  std::string message;
};

class CliOptions : public Cli {
 protected:
  void expect_refused(const std::vector<Case>& cases) {
    for (const Case& c : cases) {
      SCOPED_TRACE(c.args);
      const RunResult r = run(c.args);
      EXPECT_EQ(r.exit_code, 2) << r.err;
      EXPECT_TRUE(contains(r.err, c.message)) << r.err;
      EXPECT_TRUE(outputs().empty());
    }
  }
};

TEST_F(CliOptions, HugeResolutionUnderAnAddressSpaceLimitExitsTwoBeforeAllocating) {
  if (kAddressSanitizer) GTEST_SKIP() << "an ASan binary cannot run under ulimit -v";
  // 12000 x 12000 px: 8.6 GiB of film sums alone, against 6 GB (Slurm --mem=6G sets such a
  // limit). It died of std::bad_alloc (exit 1) once the film was allocated.
  const auto start = std::chrono::steady_clock::now();
  const RunResult r = run("scene.gltf --resolution 12000x12000 --spp 1 --env 1 -o big.exr",
                          "bash -c 'ulimit -v 6000000; exec \"$0\" \"$@\"'");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_TRUE(contains(r.err, "--resolution: a 12000x12000 render needs about ")) << r.err;
  EXPECT_TRUE(contains(r.err, "(film sums 8.6 GiB, image 4.8 GiB, pupil tables 128 MiB, in use ")) << r.err;
  EXPECT_TRUE(contains(r.err, "more than the address-space limit (ulimit -v, RLIMIT_AS) of 5.7 GiB")) << r.err;
  EXPECT_FALSE(contains(r.err, "bad_alloc")) << r.err;
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 30.0);
  EXPECT_TRUE(outputs().empty());
  // The same limit lets a small render through.
  const RunResult small =
      run("scene.gltf" + kTiny + "-q -o small.exr", "bash -c 'ulimit -v 6000000; exec \"$0\" \"$@\"'");
  EXPECT_EQ(small.exit_code, 0) << small.err;
}

TEST_F(CliOptions, NumbersTheLensCannotUseAreRefusedAsGiven) {
  expect_refused({
      {"scene.gltf --checkpoint nan" + kTiny,
       "--checkpoint: must be positive (a number of seconds above 0), got 'nan'"},
      // The count as given, not clamped to 1000000.
      {"scene.gltf --blades 1e9" + kTiny, "--blades: at most 64 blades (found 1000000000)"},
      {"scene.gltf --blades 1e10" + kTiny, "--blades: far too many blades (found 1e+10)"},
      {"scene.gltf --blades inf" + kTiny, "--blades: far too many blades (found inf)"},
      {"scene.gltf --blades -1e10" + kTiny,
       "--blades: an iris needs at least 3 blades (0 for the circular stop), found -1e+10"},
      // Rendered black with exit 0; with an iris the error blamed the lens file.
      {"scene.gltf --fstop 1e300" + kTiny,
       "--fstop: f/1e+300 needs a stop of 3.47e-299 mm, below the 1 nm a stop may have (dgauss: at most f/3.47e+07)"},
      {"scene.gltf --fstop 1e300 --blades 6" + kTiny, "--fstop: f/1e+300 needs a stop of 3.47e-299 mm"},
      {"scene.gltf --fstop 1e308" + kTiny, "--fstop: f/1e+308 needs a stop of 0 mm"},
      {"scene.gltf --aperture 1e-7" + kTiny, "--aperture: a stop of 1e-07 mm is below the 1 nm a stop may have"},
  });
  // The largest f-number the message gives still renders.
  const RunResult r = run("scene.gltf --fstop 3.4e7 --blades 6 -q -o ok.exr" + kTiny);
  EXPECT_EQ(r.exit_code, 0) << r.err;
}

TEST_F(CliOptions, InputsThatAreNotRegularFilesSaySo) {
  fs::create_directory(m_dir / "input_folder.png");
  ASSERT_EQ(::mkfifo((m_dir / "input_fifo.png").c_str(), 0666), 0);
  fs::create_symlink("input_loop_b.png", m_dir / "input_loop_a.png");
  fs::create_symlink("input_loop_a.png", m_dir / "input_loop_b.png");
  fs::create_directory(m_dir / "input_folder.exr");
  expect_refused({
      {"scene.gltf --aperture-mask input_folder.png" + kTiny, "--aperture-mask: not a regular file 'input_folder.png'"},
      {"scene.gltf --aperture-mask input_fifo.png" + kTiny, "--aperture-mask: not a regular file 'input_fifo.png'"},
      {"scene.gltf --aperture-mask input_loop_a.png" + kTiny, "--aperture-mask: not a regular file 'input_loop_a.png'"},
      {"scene.gltf --aperture-mask absent.png" + kTiny,
       "--aperture-mask: no such file 'absent.png' (built-in masks: star, pentagon, square, gaussian)"},
      {"scene.gltf --aperture-mask ''" + kTiny,
       "--aperture-mask: empty value (a grey image file or star, pentagon, square, gaussian)"},
      {"lens info dgauss --aperture-mask ''", "--aperture-mask: empty value"},
      {"scene.gltf" + kTiny + "--env input_folder.exr", "--env: not a regular file 'input_folder.exr'"},
      // OpenImageIO said "could not find a format reader".
      {"merge input_folder.exr -o merged", "input_folder.exr: not a regular file"},
      {"merge input_fifo.png -o merged", "input_fifo.png: not a regular file"},
  });
}

TEST_F(CliOptions, ConfigFileMistakesNameTheLine) {
  write_file(m_dir / "input_unknown.toml", "spp = 1\n# a comment\nbogus = 3\n");
  write_file(m_dir / "input_section.toml", "[render]\nspp = 1\n[rendre]\nspp = 2\n");
  expect_refused({
      // Was "INI was not able to parse bogus", without a line, naming the wrong format.
      {"--config input_unknown.toml scene.gltf" + kTiny, "input_unknown.toml:3: unknown key 'bogus'"},
      {"--config input_section.toml scene.gltf" + kTiny, "input_section.toml:3: unknown section '[rendre]'"},
  });
  // A byte order mark is skipped, as in lens files; [render] holds render options.
  write_file(m_dir / "input_bom.toml", "\xEF\xBB\xBFspp = 1\r\nresolution = \"16x12\"\r\nquiet = true\r\n");
  const RunResult bom = run("--config input_bom.toml scene.gltf --env 1 -o bom.exr");
  EXPECT_EQ(bom.exit_code, 0) << bom.err;
  EXPECT_EQ(read_image(m_dir / "bom.exr").width, 16);
  write_file(m_dir / "input_render.toml", "[render]\nspp = 1\nresolution = \"16x12\"\nquiet = true\n");
  const RunResult render = run("--config input_render.toml scene.gltf --env 1 -o render.exr");
  EXPECT_EQ(render.exit_code, 0) << render.err;
}

}  // namespace

namespace lr {
namespace {

// Each ray's path inside the lens is recorded (bdpt's densities) up to LensPath::kCapacity
// reflections: more is refused before anything is rendered, naming the option and the
// range; within it every integrator renders flare.
TEST_F(CliOptions, MoreLensReflectionsThanARayRecordsAreRefusedNamingTheOption) {
  const RunResult r = run("scene.gltf --resolution 8x8 --spp 1 --env 1 --integrator bdpt --lens-reflections 17 -o b.exr");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_TRUE(contains(r.err, "--lens-reflections: Value 17 not in range 0 to 16")) << r.err;
  EXPECT_TRUE(outputs().empty());
  EXPECT_EQ(run("scene.gltf --resolution 8x8 --spp 1 --env 1 --integrator bdpt --lens-reflections 2 -o b.exr").exit_code, 0);
}

}  // namespace
}  // namespace lr
