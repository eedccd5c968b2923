// Distributed renders end to end, through the built executable on the default scene at a
// small size: shards merged bit for bit equal to one render (N = 1, 2, 3, 7; a series; a tall
// image merged in several row bands at once),
// merge refusing shards of other runs (naming the option) and reporting missing, duplicate
// and incomplete ranges without writing anything, SIGINT/SIGTERM exit codes and what they
// leave behind, checkpoint + resume bit for bit equal to an uninterrupted render.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <OpenImageIO/imageio.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace fs = std::filesystem;

namespace {

const std::string kBinary = LR_LENSRENDER_BINARY;
const std::string kScene = std::string(LR_SOURCE_DIR) + "/scenes/dof.gltf";
// Rear-element sampling builds no exit-pupil tables: quicker to start.
const std::vector<std::string> kSmall = {kScene, "--resolution", "40x24", "--lens-sampling", "rear", "--seed", "3", "-q"};

std::string read_file(const fs::path& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

struct Pixels {
  int width = 0, height = 0, channels = 0;
  std::vector<unsigned char> bytes;  // as stored: float for EXR, 8-bit for PNG
  std::unique_ptr<OIIO::ImageSpec> spec;
  int attr(const std::string& name) const { return spec->get_int_attribute(name, -1); }
};

Pixels read_pixels(const fs::path& path) {
  Pixels p;
  auto in = OIIO::ImageInput::open(path.string());
  if (!in) {
    ADD_FAILURE() << path << ": " << OIIO::geterror();
    return p;
  }
  p.spec = std::make_unique<OIIO::ImageSpec>(in->spec());
  p.width = p.spec->width;
  p.height = p.spec->height;
  p.channels = p.spec->nchannels;
  p.bytes.resize(p.spec->image_bytes());
  in->read_image(0, 0, 0, p.channels, p.spec->format, p.bytes.data());
  return p;
}

// Same size and bit-identical pixels.
::testing::AssertionResult same_pixels(const fs::path& a, const fs::path& b) {
  const Pixels pa = read_pixels(a), pb = read_pixels(b);
  if (pa.bytes.empty() || pa.width != pb.width || pa.height != pb.height || pa.bytes != pb.bytes)
    return ::testing::AssertionFailure() << a << " and " << b << " differ";
  return ::testing::AssertionSuccess();
}

class Distributed : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    m_dir = fs::temp_directory_path() / ("lensrender_distributed_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(m_dir);
    fs::create_directories(m_dir);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(m_dir);
  }

  // Starts lensrender in the test folder, stdout and stderr to files there.
  pid_t start(std::vector<std::string> args) {
    args.insert(args.begin(), kBinary);
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, (m_dir / "stdout.txt").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&actions, 2, (m_dir / "stderr.txt").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    pid_t pid = 0;
    const fs::path cwd = fs::current_path();
    fs::current_path(m_dir);
    EXPECT_EQ(posix_spawn(&pid, kBinary.c_str(), &actions, nullptr, argv.data(), environ), 0);
    fs::current_path(cwd);
    posix_spawn_file_actions_destroy(&actions);
    return pid;
  }
  // Renders `base` whole into single.exr and as 3 shards (part.shard-K-of-3.exr), merged into
  // merged.exr.
  void render_single_and_three_merged_shards(const std::vector<std::string>& base) {
    ASSERT_EQ(run(with(base, {"-o", "single"})), 0) << m_err;
    std::vector<std::string> merge = {"merge"};
    for (int k = 1; k <= 3; ++k) {
      ASSERT_EQ(run(with(base, {"--shard", std::to_string(k) + "/3", "-o", "part"})), 0) << m_err;
      merge.push_back("part.shard-" + std::to_string(k) + "-of-3.exr");
    }
    ASSERT_EQ(run(with(merge, {"-o", "merged", "-q"})), 0) << m_err;
  }
  int wait_for(pid_t pid) {
    int status = 0;
    waitpid(pid, &status, 0);
    m_err = read_file(m_dir / "stderr.txt");
    fs::remove(m_dir / "stdout.txt");
    fs::remove(m_dir / "stderr.txt");
    return WIFEXITED(status) ? WEXITSTATUS(status) : 1000 + WTERMSIG(status);
  }
  int run(const std::vector<std::string>& args) { return wait_for(start(args)); }
  static std::vector<std::string> with(std::vector<std::string> args, const std::vector<std::string>& more) {
    args.insert(args.end(), more.begin(), more.end());
    return args;
  }
  // Files in the test folder, sorted; temporaries included (their names start with '.').
  std::vector<std::string> files() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(m_dir)) names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
  }
  bool no_temporaries() const {
    for (const auto& name : files())
      if (name.find(".lrtmp-") != std::string::npos) return false;
    return true;
  }
  fs::path path(const std::string& name) const { return m_dir / name; }

  fs::path m_dir;
  std::string m_err;
};

TEST_F(Distributed, ShardsMergeToTheSingleRenderBitForBit) {
  const auto base = with(kSmall, {"--spp", "7"});
  ASSERT_EQ(run(with(base, {"-o", "single"})), 0) << m_err;
  for (const int n : {1, 2, 3, 7}) {
    std::vector<std::string> merge = {"merge"};
    for (int k = 1; k <= n; ++k) {
      const std::string shard = std::to_string(k) + "/" + std::to_string(n);
      ASSERT_EQ(run(with(base, {"--shard", shard, "-o", "part"})), 0) << m_err;
      merge.push_back("part.shard-" + std::to_string(k) + "-of-" + std::to_string(n) + ".exr");
    }
    ASSERT_EQ(run(with(merge, {"-o", "merged" + std::to_string(n), "-q"})), 0) << m_err;
    EXPECT_TRUE(same_pixels(path("single.exr"), path("merged" + std::to_string(n) + ".exr"))) << n << " shards";
    EXPECT_TRUE(same_pixels(path("single.png"), path("merged" + std::to_string(n) + ".png"))) << n << " shards";
    EXPECT_EQ(read_pixels(path("merged" + std::to_string(n) + ".exr")).attr("lensrender:spp"), 7);
  }
}

TEST_F(Distributed, ShardsOfAnAovRenderMergeToTheSingleRenderWithTheIdNames) {
  // Every AOV channel of the merged EXR equals the single render's, bit for bit, and the
  // merge writes the id names the shards carry.
  const auto base = with(kSmall, {"--spp", "5", "--aov", "all", "--aov-camera", "pinhole"});
  ASSERT_EQ(run(with(base, {"-o", "single"})), 0) << m_err;
  for (int k = 1; k <= 2; ++k) ASSERT_EQ(run(with(base, {"--shard", std::to_string(k) + "/2", "-o", "part"})), 0) << m_err;
  EXPECT_FALSE(fs::exists(path("part.ids.json")));
  ASSERT_EQ(run({"merge", "part.shard-1-of-2.exr", "part.shard-2-of-2.exr", "-o", "merged", "-q"}), 0) << m_err;
  EXPECT_EQ(read_pixels(path("single.exr")).channels, 3 + 17);  // Z, N 3, albedo 3, P 3, ids 2, coc, variance 3, spp
  EXPECT_TRUE(same_pixels(path("single.exr"), path("merged.exr")));
  EXPECT_TRUE(same_pixels(path("single.png"), path("merged.png")));
  const std::string names = read_file(path("single.ids.json"));
  EXPECT_EQ(read_file(path("merged.ids.json")), names);
  EXPECT_NE(names.find("\"box_0.5m\""), std::string::npos) << names;
}

TEST_F(Distributed, AResumedAovRenderEqualsTheSingleRender) {
  const auto base = with(kSmall, {"--spp", "40", "--aov", "Z,coc,variance,spp", "--threads", "1"});
  ASSERT_EQ(run(with(base, {"-o", "single"})), 0) << m_err;
  // Interrupted after its first checkpoint, then resumed from it.
  const pid_t pid = start(with(base, {"-o", "resumed", "--checkpoint", "0.001"}));
  for (int i = 0; i < 2000 && !fs::exists(path("resumed.checkpoint.exr")); ++i) usleep(1000);
  kill(pid, SIGINT);
  wait_for(pid);
  ASSERT_TRUE(fs::exists(path("resumed.checkpoint.exr")));  // stopped before the end
  ASSERT_EQ(run(with(base, {"-o", "resumed", "--checkpoint", "0.001", "--resume"})), 0) << m_err;
  EXPECT_TRUE(same_pixels(path("single.exr"), path("resumed.exr")));
}

TEST_F(Distributed, ATallImageMergesInParallelBandsBitForBit) {
  // 600 rows: the merge's bands of 256 rows (two whole, one of 88) run at once.
  const std::vector<std::string> base = {kScene, "--resolution", "12x600", "--lens-sampling", "rear", "--seed", "5",
                                         "-q", "--spp", "3"};
  ASSERT_EQ(run(with(base, {"-o", "single"})), 0) << m_err;
  for (int k = 1; k <= 3; ++k) ASSERT_EQ(run(with(base, {"--shard", std::to_string(k) + "/3", "-o", "part"})), 0) << m_err;
  ASSERT_EQ(run({"merge", "part.shard-1-of-3.exr", "part.shard-2-of-3.exr", "part.shard-3-of-3.exr", "-o", "merged", "-q"}), 0)
      << m_err;
  EXPECT_TRUE(same_pixels(path("single.exr"), path("merged.exr")));
  EXPECT_TRUE(same_pixels(path("single.png"), path("merged.png")));
}

TEST_F(Distributed, SlurmDryRunGivesTheMergeJobTheRenderTasksCores) {
  // The merge decodes its shards in parallel bands, so its job asks for --threads cores too.
  const std::string command = kBinary + " slurm " + kScene + " --shards 2 --threads 3 --dry-run -o " + path("dry").string();
  FILE* pipe = popen(command.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::string out;
  char buffer[4096];
  for (size_t n; (n = fread(buffer, 1, sizeof buffer, pipe)) > 0;) out.append(buffer, n);
  ASSERT_EQ(pclose(pipe), 0) << out;
  const size_t merge = out.find("slurm-merge.sh");
  ASSERT_NE(merge, std::string::npos) << out;
  EXPECT_NE(out.substr(0, merge).find("#SBATCH --cpus-per-task=3\n"), std::string::npos) << out;
  EXPECT_NE(out.substr(merge).find("#SBATCH --cpus-per-task=3\n"), std::string::npos) << out;
}

TEST_F(Distributed, EveryImageOfASeriesIsItsOwnShardSetWithTheContactSheet) {
  const auto base = with(kSmall, {"--spp", "4", "--film", "36.2,36.5"});
  ASSERT_EQ(run(with(base, {"-o", "single"})), 0) << m_err;
  ASSERT_EQ(run(with(base, {"--shard", "1/2", "-o", "s"})), 0) << m_err;
  // The second shard one image at a time (what a Slurm array task does).
  ASSERT_EQ(run(with(base, {"--shard", "2/2", "--image", "2", "-o", "s"})), 0) << m_err;
  ASSERT_EQ(run(with(base, {"--shard", "2/2", "--image", "1", "-o", "s"})), 0) << m_err;
  ASSERT_EQ(run({"merge", "s_film36.2.shard-1-of-2.exr", "s_film36.5.shard-1-of-2.exr", "s_film36.2.shard-2-of-2.exr",
                 "s_film36.5.shard-2-of-2.exr", "-o", "m", "-q"}),
            0)
      << m_err;
  for (const char* name : {"_film36.2.exr", "_film36.5.exr", "_film36.2.png", "_film36.5.png", "_sheet.png"})
    EXPECT_TRUE(same_pixels(path(std::string("single") + name), path(std::string("m") + name))) << name;
}

TEST_F(Distributed, MergeRefusesShardsOfAnotherRunNamingTheOption) {
  ASSERT_EQ(run(with(kSmall, {"--spp", "4", "--shard", "1/2", "-o", "a"})), 0) << m_err;
  ASSERT_EQ(run(with(kSmall, {"--spp", "4", "--shard", "2/2", "--max-depth", "3", "-o", "b"})), 0) << m_err;
  EXPECT_EQ(run({"merge", "a.shard-1-of-2.exr", "b.shard-2-of-2.exr", "-o", "m"}), 2);
  EXPECT_NE(m_err.find("--max-depth (5 in a.shard-1-of-2.exr, 3 in b.shard-2-of-2.exr) differs"), std::string::npos)
      << m_err;
  EXPECT_EQ(files(), (std::vector<std::string>{"a.shard-1-of-2.exr", "b.shard-2-of-2.exr"}));
}

// A grey 8-bit PNG mask, `value` everywhere but a dark corner.
void write_mask(const fs::path& path, unsigned char value) {
  std::vector<unsigned char> pixels(8 * 8, value);
  pixels[0] = 10;
  auto out = OIIO::ImageOutput::create(path.string());
  ASSERT_TRUE(out && out->open(path.string(), OIIO::ImageSpec(8, 8, 1, OIIO::TypeDesc::UINT8)));
  ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, pixels.data()));
  ASSERT_TRUE(out->close());
}

TEST_F(Distributed, AnApertureMaskFileCountsByItsContentNotItsPath) {
  write_mask(path("mask.png"), 200);
  fs::copy_file(path("mask.png"), path("copy.png"));
  const auto base = with(kSmall, {"--spp", "4"});
  ASSERT_EQ(run(with(base, {"--aperture-mask", "mask.png", "-o", "single"})), 0) << m_err;
  ASSERT_EQ(run(with(base, {"--aperture-mask", "mask.png", "--shard", "1/2", "-o", "a"})), 0) << m_err;
  ASSERT_EQ(run(with(base, {"--aperture-mask", "copy.png", "--shard", "2/2", "-o", "a"})), 0) << m_err;
  ASSERT_EQ(run({"merge", "a.shard-1-of-2.exr", "a.shard-2-of-2.exr", "-o", "m", "-q"}), 0) << m_err;
  EXPECT_TRUE(same_pixels(path("single.exr"), path("m.exr")));
  // The same path with other content is another run.
  write_mask(path("mask.png"), 120);
  ASSERT_EQ(run(with(base, {"--aperture-mask", "mask.png", "--shard", "2/2", "-o", "b"})), 0) << m_err;
  EXPECT_EQ(run({"merge", "a.shard-1-of-2.exr", "b.shard-2-of-2.exr", "-o", "n"}), 2);
  EXPECT_NE(m_err.find("--aperture-mask"), std::string::npos) << m_err;
}

// A --coating file (issue 26) likewise: a copy under another name is the same run; the
// same name with other layers (the file edited between shards) is not.
TEST_F(Distributed, ACoatingFileCountsByItsContentNotItsName) {
  const auto write_coating = [&](const fs::path& p, double index) {
    std::ofstream(p) << "{\"name\": \"ar\", \"layers\": [{\"index\": " << index
                     << ", \"quarter_waves\": 1, \"design_wavelength_nm\": 550}]}\n";
  };
  write_coating(path("coat.json"), 1.38);
  fs::copy_file(path("coat.json"), path("copy.json"));
  const auto base = with(kSmall, {"--spp", "4", "--lens-reflections", "2"});
  ASSERT_EQ(run(with(base, {"--coating", "coat.json", "--shard", "1/2", "-o", "s"})), 0) << m_err;
  ASSERT_EQ(run(with(base, {"--coating", "copy.json", "--shard", "2/2", "-o", "s"})), 0) << m_err;
  ASSERT_EQ(run({"merge", "s.shard-1-of-2.exr", "s.shard-2-of-2.exr", "-o", "m", "-q"}), 0) << m_err;
  write_coating(path("coat.json"), 1.45);
  ASSERT_EQ(run(with(base, {"--coating", "coat.json", "--shard", "2/2", "-o", "t"})), 0) << m_err;
  EXPECT_EQ(run({"merge", "s.shard-1-of-2.exr", "t.shard-2-of-2.exr", "-o", "n"}), 2);
  EXPECT_NE(m_err.find("--coating (file fnv1a64:"), std::string::npos) << m_err;
}

TEST_F(Distributed, MergeReportsMissingDuplicateAndIncompleteRangesAndWritesNothing) {
  for (const char* k : {"1/3", "3/3"}) ASSERT_EQ(run(with(kSmall, {"--spp", "6", "--shard", k, "-o", "p"})), 0) << m_err;
  EXPECT_EQ(run({"merge", "p.shard-1-of-3.exr", "p.shard-3-of-3.exr", "-o", "m"}), 2);
  EXPECT_NE(m_err.find("samples [2, 4) of 6 are missing: shard 2 of 3 ('p.shard-2-of-3.exr')"), std::string::npos) << m_err;
  EXPECT_NE(m_err.find("nothing written"), std::string::npos) << m_err;

  EXPECT_EQ(run({"merge", "p.shard-1-of-3.exr", "p.shard-3-of-3.exr", "p.shard-1-of-3.exr", "-o", "m"}), 2);
  EXPECT_NE(m_err.find("samples [0, 2) are in both 'p.shard-1-of-3.exr' and 'p.shard-1-of-3.exr' (duplicate)"),
            std::string::npos)
      << m_err;
  // Shards of other splits may mix when their ranges tile the samples: 1/3 is [0, 2), 2/3 of
  // a 2-split would be [3, 6) and overlaps 3/3's [4, 6).
  ASSERT_EQ(run(with(kSmall, {"--spp", "6", "--shard", "2/2", "-o", "q"})), 0) << m_err;
  EXPECT_EQ(run({"merge", "p.shard-1-of-3.exr", "q.shard-2-of-2.exr", "p.shard-3-of-3.exr", "-o", "m"}), 2);
  EXPECT_NE(m_err.find("samples [2, 3) of 6 are missing"), std::string::npos) << m_err;
  EXPECT_NE(m_err.find("samples [4, 6) are in both 'q.shard-2-of-2.exr' and 'p.shard-3-of-3.exr'"), std::string::npos) << m_err;
  for (const auto& name : files()) EXPECT_EQ(name.rfind("m", 0), std::string::npos) << name;
}

TEST_F(Distributed, BadShardAndImageOptionsExitTwoNamingTheOption) {
  for (const char* bad : {"0/3", "4/3", "3", "a/b", "1/5"}) {
    EXPECT_EQ(run(with(kSmall, {"--spp", "4", "--shard", bad})), 2) << bad;
    EXPECT_EQ(m_err.rfind("lensrender: --shard: ", 0), 0u) << bad << ": " << m_err;
  }
  EXPECT_EQ(run(with(kSmall, {"--spp", "4", "--film", "36.2,36.5", "--image", "3"})), 2);
  EXPECT_EQ(m_err.rfind("lensrender: --image: the series has 2 images", 0), 0u) << m_err;
  EXPECT_TRUE(files().empty());
}

// A render long enough to be interrupted (4096 spp of 40x24 take seconds). Its --dump-rays
// file is written just before the render starts: a sign that it is under way.
std::vector<std::string> long_render(const std::string& output) {
  std::vector<std::string> args = kSmall;
  args.insert(args.end(), {"--spp", "4096", "--threads", "2", "--dump-rays", "rays.csv", "-o", output});
  return args;
}

void wait_until_exists(const fs::path& p, double timeout_s) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (!fs::exists(p) && std::chrono::steady_clock::now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(20));
}

TEST_F(Distributed, InterruptWritesTheSamplesDoneWithinASecondAndExits130) {
  const pid_t pid = start(long_render("img"));
  wait_until_exists(path("rays.csv"), 30);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const auto signalled = std::chrono::steady_clock::now();
  kill(pid, SIGINT);
  EXPECT_EQ(wait_for(pid), 130) << m_err;
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - signalled).count(), 1.0);
  const Pixels image = read_pixels(path("img.exr"));
  EXPECT_EQ(image.attr("lensrender:interrupted"), 1);
  const int done = image.attr("lensrender:spp_done"), done_max = image.attr("lensrender:spp_done_max");
  EXPECT_GE(done, 0);
  EXPECT_LT(done_max, 4096);
  EXPECT_LE(done_max - done, 16);  // one pass
  EXPECT_TRUE(fs::exists(path("img.png")));
  EXPECT_TRUE(no_temporaries());
  EXPECT_NE(m_err.find("interrupted by signal 2"), std::string::npos) << m_err;
}

// The first signal stops the render and starts writing the image; a second one 30 ms later,
// while the image is being written (a 1000x750 EXR takes longer than that to compress), ends
// the process at once, with its own exit code, leaving no file and no temporary behind.
TEST_F(Distributed, SecondSignalWhileWritingExitsAtOnceLeavingNothing) {
  auto args = long_render("img");
  args.insert(args.end(), {"--resolution", "1000x750"});
  const pid_t pid = start(args);
  wait_until_exists(path("rays.csv"), 30);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  kill(pid, SIGINT);
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  kill(pid, SIGTERM);
  EXPECT_EQ(wait_for(pid), 143) << m_err;
  EXPECT_EQ(files(), std::vector<std::string>{"rays.csv"});  // written before the render
}

// Issue 25: a signal while nothing has been rendered yet (the exit-pupil tables of a
// dispersive Zemax lens, three wavelength bands, take seconds to build) ends the process
// within a second, leaving nothing; so does one while a finished render's --stats output
// blocks (a FIFO no one reads), and the images it wrote stay.
TEST_F(Distributed, SignalsWhileBuildingPupilTablesOrBlockedOnAnOutputEndTheRunAtOnce) {
  const std::string lens = std::string(LR_SOURCE_DIR) + "/lenses/zemax/lens1.zmx";
  const pid_t building = start({kScene, "--lens", lens, "--resolution", "32x32", "--spp", "1", "-q", "-o", "img"});
  std::this_thread::sleep_for(std::chrono::milliseconds(700));
  auto signalled = std::chrono::steady_clock::now();
  kill(building, SIGINT);
  EXPECT_EQ(wait_for(building), 130) << m_err;
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - signalled).count(), 1.0);
  EXPECT_TRUE(files().empty()) << files().size() << " files";

  ASSERT_EQ(::mkfifo(path("stats.json").c_str(), 0600), 0);
  const pid_t blocked = start(with(kSmall, {"--spp", "2", "--stats", "stats.json", "-o", "done"}));
  wait_until_exists(path("done.png"), 30);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // now opening the FIFO
  signalled = std::chrono::steady_clock::now();
  kill(blocked, SIGTERM);
  EXPECT_EQ(wait_for(blocked), 143) << m_err;
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - signalled).count(), 1.0);
  EXPECT_TRUE(fs::exists(path("done.exr")));
  EXPECT_TRUE(no_temporaries());
}

TEST_F(Distributed, TerminatedCheckpointedRenderResumesBitIdentical) {
  auto args = kSmall;
  args.insert(args.end(), {"--spp", "3000", "--threads", "2"});
  ASSERT_EQ(run(with(args, {"-o", "whole"})), 0) << m_err;
  const pid_t pid = start(with(args, {"-o", "cp", "--checkpoint", "0.05"}));
  // Terminated as soon as its first checkpoint is there: the render is about half a second
  // on a quiet machine, and a pause here (there was one of 200 ms) raced its end.
  wait_until_exists(path("cp.checkpoint.exr"), 20);
  kill(pid, SIGTERM);
  ASSERT_EQ(wait_for(pid), 143) << m_err;
  EXPECT_TRUE(no_temporaries());
  EXPECT_FALSE(fs::exists(path("cp.exr")));
  // Another run's checkpoint is refused, naming the option ...
  EXPECT_EQ(run(with(kSmall, {"--spp", "3000", "--seed", "4", "-o", "cp", "--resume"})), 2);
  EXPECT_NE(m_err.find("--resume: 'cp.checkpoint.exr' is from another run: --seed (4 in this command, 3 in cp.checkpoint.exr) differs"),
            std::string::npos)
      << m_err;
  // ... and the same command resumes to the same bits, then removes its checkpoint.
  ASSERT_EQ(run(with(args, {"-o", "cp", "--checkpoint", "0.05", "--resume"})), 0) << m_err;
  EXPECT_TRUE(same_pixels(path("whole.exr"), path("cp.exr")));
  EXPECT_FALSE(fs::exists(path("cp.checkpoint.exr")));
}

TEST_F(Distributed, AnInterruptedShardIsIncompleteUntilResumed) {
  auto args = kSmall;
  args.insert(args.end(), {"--spp", "3000", "--threads", "2", "--shard", "2/2", "-o", "p"});
  const pid_t pid = start(with(args, {"--checkpoint", "0.05"}));
  wait_until_exists(path("p.shard-2-of-2.exr"), 20);
  kill(pid, SIGINT);
  ASSERT_EQ(wait_for(pid), 130) << m_err;
  ASSERT_EQ(run(with(kSmall, {"--spp", "3000", "--shard", "1/2", "-o", "p", "--max-depth", "5"})), 0) << m_err;
  EXPECT_EQ(run({"merge", "p.shard-1-of-2.exr", "p.shard-2-of-2.exr", "-o", "m"}), 2);
  EXPECT_NE(m_err.find("'p.shard-2-of-2.exr': shard 2 of 2 is incomplete"), std::string::npos) << m_err;
  ASSERT_EQ(run(with(args, {"--resume"})), 0) << m_err;
  EXPECT_EQ(run({"merge", "p.shard-1-of-2.exr", "p.shard-2-of-2.exr", "-o", "m", "-q"}), 0) << m_err;
}

// Light tracing (issue 21) splats anywhere on the film, into the same exact sums: shards
// merge and an interrupted render resumes to the single render's bits as with path tracing,
// and the integrator is part of the run identity.
// Light paths splat anywhere on the film (light tracing, bdpt's t = 1 joins): shards, merges
// and resumes stay exact all the same.
class DistributedLightPaths : public Distributed, public ::testing::WithParamInterface<const char*> {};

TEST_P(DistributedLightPaths, ShardAndResumeBitForBit) {
  const std::string integrator = GetParam();
  const auto base = with(kSmall, {"--spp", "6", "--integrator", integrator, "--threads", "2"});
  ASSERT_NO_FATAL_FAILURE(render_single_and_three_merged_shards(base));
  EXPECT_TRUE(same_pixels(path("single.exr"), path("merged.exr")));
  EXPECT_EQ(read_pixels(path("merged.exr")).attr("lensrender:spp"), 6);
  // A path-traced shard is another run.
  ASSERT_EQ(run(with(kSmall, {"--spp", "6", "--shard", "1/3", "-o", "path"})), 0) << m_err;
  EXPECT_EQ(run({"merge", "path.shard-1-of-3.exr", "part.shard-2-of-3.exr", "part.shard-3-of-3.exr", "-o", "mixed", "-q"}), 2);
  EXPECT_NE(m_err.find("--integrator"), std::string::npos) << m_err;

  // Long enough that the checkpoint comes before the end (bdpt costs about 4 light paths).
  const std::string spp = integrator == "bdpt" ? "1000" : "3000";
  auto args = with(kSmall, {"--spp", spp, "--integrator", integrator, "--threads", "2"});
  ASSERT_EQ(run(with(args, {"-o", "whole"})), 0) << m_err;
  const pid_t pid = start(with(args, {"-o", "cp", "--checkpoint", "0.05"}));
  wait_until_exists(path("cp.checkpoint.exr"), 20);  // then at once (as above)
  kill(pid, SIGTERM);
  ASSERT_EQ(wait_for(pid), 143) << m_err;
  ASSERT_EQ(run(with(args, {"-o", "cp", "--checkpoint", "0.05", "--resume"})), 0) << m_err;
  EXPECT_TRUE(same_pixels(path("whole.exr"), path("cp.exr")));
}

INSTANTIATE_TEST_SUITE_P(Integrators, DistributedLightPaths, ::testing::Values("light", "bdpt"));

// bdpt's manifold joins (a scene with a glass and a mirror sphere) splat from their own draws
// per light path and per camera vertex: through each camera model, shards merge to the single
// render's bits.
class DistributedManifoldJoins : public Distributed, public ::testing::WithParamInterface<const char*> {};

TEST_P(DistributedManifoldJoins, ShardsMergeToTheSingleRenderBitForBit) {
  const std::vector<std::string> base = {std::string(LR_SOURCE_DIR) + "/scenes/cornell.gltf", "--resolution", "40x24",
                                         "--spp", "4", "--integrator", "bdpt", "--camera-model", GetParam(),
                                         "--threads", "2", "--seed", "5", "-q"};
  ASSERT_NO_FATAL_FAILURE(render_single_and_three_merged_shards(base));
  EXPECT_TRUE(same_pixels(path("single.exr"), path("merged.exr")));
  // The joins are on: the image differs from bdpt without them.
  ASSERT_EQ(run(with(base, {"--manifold-joins", "off", "-o", "off"})), 0) << m_err;
  EXPECT_FALSE(same_pixels(path("single.exr"), path("off.exr")));
}

INSTANTIATE_TEST_SUITE_P(Cameras, DistributedManifoldJoins, ::testing::Values("realistic", "thin-lens", "pinhole"),
                         [](const ::testing::TestParamInfo<const char*>& info) {
                           std::string name = info.param;
                           std::erase(name, '-');
                           return name;
                         });

}  // namespace
