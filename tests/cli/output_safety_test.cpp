// Issue 25 through the built executable: a failed late output keeps what the run finished
// (series contact sheet and --stats onto a full device: private device nodes in the test's
// folder, never the real /dev), outputs checked before the render with the temporary name
// they will use (long names, a dangling symbolic link), merges and resumes refusing a scene
// whose referenced files changed, Slurm job scripts that hold hostile paths as data, lens
// tools writing through the render's output code, escaped lens-file comments and range
// messages a person would write.
#include <sys/stat.h>
#include <sys/sysmacros.h>

#include <chrono>
#include <cstdlib>

#include "cli/cli_support.h"

using namespace lr_cli_test;

namespace {

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

class CliOutputs : public Cli {
 protected:
  mode_t file_type(const std::string& name) const {
    struct stat s {};
    if (::lstat((m_dir / name).c_str(), &s) != 0) return 0;
    return s.st_mode & S_IFMT;
  }
  // /dev/full's twin (1, 7) in the test's folder; false when not allowed (needs root).
  bool make_full_device(const std::string& name) const {
    return ::mknod((m_dir / name).c_str(), S_IFCHR | 0666, makedev(1, 7)) == 0;
  }
  double seconds_for(const std::string& args, RunResult* result) {
    const auto start = std::chrono::steady_clock::now();
    *result = run(args, "timeout 120");
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  // Is there a file named `name` anywhere under the test folder?
  bool any_file_named(const std::string& name) const {
    for (const auto& e : fs::recursive_directory_iterator(m_dir))
      if (e.path().filename() == name) return true;
    return false;
  }
};

TEST_F(CliOutputs, SeriesWhoseContactSheetFailsKeepsItsImages) {
  if (!make_full_device("s_sheet.png")) GTEST_SKIP() << "making device nodes needs root";
  const RunResult r = run("scene.gltf --film 36.2,36.4 -o s" + kTiny);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_TRUE(contains(r.err, "s_sheet.png")) << r.err;
  EXPECT_TRUE(contains(r.err, "disk is full")) << r.err;
  EXPECT_TRUE(contains(r.err, "s_film36.2.exr")) << "the message lists what was written: " << r.err;
  EXPECT_EQ(file_type("s_sheet.png"), mode_t(S_IFCHR));
  for (const char* name : {"s_film36.2.exr", "s_film36.2.png", "s_film36.4.exr", "s_film36.4.png"}) {
    SCOPED_TRACE(name);
    ASSERT_TRUE(fs::is_regular_file(m_dir / name)) << "a finished image is never removed because another output failed";
    EXPECT_EQ(read_image(m_dir / name).width, 32);
  }
}

TEST_F(CliOutputs, FailedStatsKeepsTheImagesItReplacedWithCompleteOnes) {
  if (!make_full_device("full_stats.json")) GTEST_SKIP() << "making device nodes needs root";
  ASSERT_EQ(run("scene.gltf -o r" + kTiny).exit_code, 0);
  ASSERT_TRUE(fs::exists(m_dir / "r.exr"));
  // The re-render at another size: its images are complete when the --stats write fails.
  const RunResult r = run("scene.gltf -o r --stats full_stats.json --resolution 40x30 --spp 2 --env 1");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_TRUE(contains(r.err, "full_stats.json")) << r.err;
  EXPECT_TRUE(contains(r.err, "r.exr")) << r.err;
  for (const char* name : {"r.exr", "r.png"}) {
    SCOPED_TRACE(name);
    ASSERT_TRUE(fs::is_regular_file(m_dir / name)) << "the good image of the run before must not be deleted";
    EXPECT_EQ(read_image(m_dir / name).width, 40) << "replaced by the complete new image";
  }
  EXPECT_EQ(outputs(), (std::vector<std::string>{"r.exr", "r.png"})) << "no temporary left";
}

TEST_F(CliOutputs, LongOutputNamesRenderOrFailBeforeTheRender) {
  // 243-251 characters passed the check, then the temporary name (longer) failed after the
  // render. They render now; a name whose file would not fit 255 bytes fails at once.
  for (const size_t length : {243u, 251u}) {
    SCOPED_TRACE(length);
    const std::string base(length, 'b');
    const RunResult r = run("scene.gltf -q -o " + base + kTiny);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_TRUE(fs::is_regular_file(m_dir / (base + ".exr")));
    EXPECT_TRUE(fs::is_regular_file(m_dir / (base + ".png")));
    fs::remove(m_dir / (base + ".exr"));
    fs::remove(m_dir / (base + ".png"));
    EXPECT_TRUE(outputs().empty()) << outputs().front();
  }
  // Every output, with the temporary name it will use: BASE.checkpoint.exr (15 more bytes).
  RunResult checkpoint;
  const double checkpoint_s = seconds_for("scene.gltf --env 1 --spp 4096 --checkpoint 100 -o " + std::string(245, 'c'), &checkpoint);
  EXPECT_EQ(checkpoint.exit_code, 2) << checkpoint.err;
  EXPECT_TRUE(contains(checkpoint.err, "--checkpoint")) << checkpoint.err;
  EXPECT_LT(checkpoint_s, 60.0) << "refused before rendering";
  RunResult single;
  const double single_s = seconds_for("scene.gltf --env 1 --spp 4096 -o " + std::string(252, 'd'), &single);
  EXPECT_EQ(single.exit_code, 2) << single.err;
  EXPECT_TRUE(contains(single.err, "--output")) << single.err;
  EXPECT_LT(single_s, 60.0);
  EXPECT_TRUE(outputs().empty());
}

TEST_F(CliOutputs, OutputFolderThatIsADanglingLinkFailsBeforeTheRender) {
  fs::create_symlink("nowhere/deeper", m_dir / "gone");
  for (const char* option : {"-o gone/out", "-o out.png --stats gone/stats.json", "-o gone/sub/out.exr"}) {
    SCOPED_TRACE(option);
    RunResult r;
    const double seconds = seconds_for(std::string("scene.gltf --env 1 --spp 4096 ") + option, &r);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_TRUE(contains(r.err, "gone")) << r.err;
    EXPECT_TRUE(contains(r.err, "symbolic link")) << r.err;
    EXPECT_LT(seconds, 60.0) << "refused before rendering";
    EXPECT_TRUE(outputs().empty());
    EXPECT_FALSE(fs::exists(m_dir / "nowhere"));
  }
}

// An OBJ plane at z = -3 with its material in a library, seen by --look-from.
void write_obj_scene(const fs::path& dir, const std::string& kd) {
  write_file(dir / "input_plane.obj",
             "mtllib input_plane.mtl\nv -10 -10 -3\nv 10 -10 -3\nv 10 10 -3\nv -10 10 -3\nusemtl white\nf 1 2 3 4\n");
  write_file(dir / "input_plane.mtl", "newmtl white\nKd " + kd + "\n");
}

TEST_F(CliOutputs, MergeAndResumeRefuseASceneWhoseReferencedFilesChanged) {
  const std::string obj = "input_plane.obj --look-from 0,0,0 --look-at 0,0,-1 --spp 2 --resolution 16x12 --env 1 -q ";
  write_obj_scene(m_dir, "0.8 0.8 0.8");
  ASSERT_EQ(run(obj + "--shard 1/2 -o o").exit_code, 0);
  write_obj_scene(m_dir, "0.2 0.8 0.8");  // the material library only: the .obj is the same
  ASSERT_EQ(run(obj + "--shard 2/2 -o o").exit_code, 0);
  const RunResult merge = run("merge o.shard-1-of-2.exr o.shard-2-of-2.exr -o merged -q");
  EXPECT_EQ(merge.exit_code, 2) << merge.err;
  EXPECT_TRUE(contains(merge.err, "input_plane.mtl")) << merge.err;
  EXPECT_FALSE(fs::exists(m_dir / "merged.exr"));
  const RunResult resume = run(obj + "--shard 1/2 --resume -o o");
  EXPECT_EQ(resume.exit_code, 2) << resume.err;
  EXPECT_TRUE(contains(resume.err, "another run")) << resume.err;

  // glTF: an external buffer whose unused tail changed is another file, so another run.
  const std::string gltf = plane_gltf(3.0);
  const size_t uri = gltf.find("data:application/octet-stream;base64,");
  ASSERT_NE(uri, std::string::npos);
  std::string external = gltf.substr(0, uri) + "input_plane.bin" + gltf.substr(gltf.find('"', uri));
  const size_t length = external.find("\"byteLength\":60,\"uri\"");
  ASSERT_NE(length, std::string::npos);
  external.replace(length, 16, "\"byteLength\":64,");  // four bytes after the views
  write_file(m_dir / "input_plane.gltf", external);
  const float positions[12] = {-10, -10, -3, 10, -10, -3, 10, 10, -3, -10, 10, -3};
  const uint16_t indices[6] = {0, 1, 2, 0, 2, 3};
  std::string buffer(reinterpret_cast<const char*>(positions), sizeof positions);
  buffer.append(reinterpret_cast<const char*>(indices), sizeof indices);
  write_file(m_dir / "input_plane.bin", buffer + "tail");
  const std::string g = "input_plane.gltf --spp 2 --resolution 16x12 --env 1 -q ";
  ASSERT_EQ(run(g + "--shard 1/2 -o g").exit_code, 0);
  write_file(m_dir / "input_plane.bin", buffer + "TAIL");
  ASSERT_EQ(run(g + "--shard 2/2 -o g").exit_code, 0);
  const RunResult gmerge = run("merge g.shard-1-of-2.exr g.shard-2-of-2.exr -o gmerged -q");
  EXPECT_EQ(gmerge.exit_code, 2) << gmerge.err;
  EXPECT_TRUE(contains(gmerge.err, "input_plane.bin")) << gmerge.err;
  // Unchanged, the same files merge.
  write_file(m_dir / "input_plane.bin", buffer + "tail");
  ASSERT_EQ(run(g + "--shard 2/2 -o g").exit_code, 0);
  const RunResult same = run("merge g.shard-1-of-2.exr g.shard-2-of-2.exr -o gmerged -q");
  EXPECT_EQ(same.exit_code, 0) << same.err;
}

// The scripts a fake sbatch (on PATH, in the test's folder) received, in order.
std::vector<fs::path> submitted_scripts(const fs::path& dir) {
  std::vector<fs::path> scripts;
  for (int i = 0; fs::exists(dir / "copies" / ("script" + std::to_string(i) + ".sh")); ++i)
    scripts.push_back(dir / "copies" / ("script" + std::to_string(i) + ".sh"));
  return scripts;
}

TEST_F(CliOutputs, SlurmScriptsHoldHostilePathsAsData) {
  // A fake sbatch keeps a copy of each script and prints a job id.
  fs::create_directories(m_dir / "bin");
  fs::create_directories(m_dir / "copies");
  write_file(m_dir / "bin" / "sbatch",
             "#!/bin/sh\nfor a; do last=$a; done\nn=$(ls \"$SBATCH_COPIES\" | wc -l)\n"
             "cp \"$last\" \"$SBATCH_COPIES/script$n.sh\"\necho 4$n\n");
  fs::permissions(m_dir / "bin" / "sbatch", fs::perms::owner_all);
  // Every shell metacharacter in the scene's folder, a newline included (a command word
  // holds it quoted); the output folder the same but the newline, which no #SBATCH line
  // can hold, and with a double quote (the log path is written single-quoted).
  const std::string nasty = " sp 'q' $(touch pwned1) `touch pwned2`; touch pwned3 & |x| *";
  const fs::path scene_dir = m_dir / ("input_scene" + nasty + "\nline2");
  fs::create_directories(scene_dir);
  write_file(scene_dir / "scene.gltf", plane_gltf(3.0));
  const std::string out = (m_dir / ("out\"dq\" $(touch pwned4) `touch pwned5`; x %j") / "res").string();
  ::setenv("LR_TEST_SCENE", (scene_dir / "scene.gltf").c_str(), 1);
  ::setenv("LR_TEST_OUT", out.c_str(), 1);
  const std::string env = "PATH=\"$PWD/bin:$PATH\" SBATCH_COPIES=\"$PWD/copies\"";
  const std::string common = " --resolution 16x12 --spp 2 --env 1 --lens-sampling rear --shards 2 ";
  const RunResult r = run("slurm \"$LR_TEST_SCENE\"" + common + "-o \"$LR_TEST_OUT\"", env);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<fs::path> scripts = submitted_scripts(m_dir);
  ASSERT_EQ(scripts.size(), 2u) << r.out;
  for (const fs::path& script : scripts) {
    SCOPED_TRACE(script.filename().string());
    EXPECT_EQ(std::system(("bash -n '" + script.string() + "'").c_str()), 0) << read_file(script);
    // One #SBATCH line per option, each whole: the log path single-quoted, % doubled.
    const std::string text = read_file(script);
    EXPECT_TRUE(contains(text, "\n#SBATCH --output='" + out.substr(0, out.size() - 6) + "%%j/res.slurm-"))
        << text;
  }
  // Run them as Slurm would: each array task, then the merge. They render and merge the
  // scene under its real name, and nothing in a path ran as a command.
  for (int task = 0; task < 2; ++task) {
    const std::string command = "cd '" + m_dir.string() + "' && SLURM_ARRAY_TASK_ID=" + std::to_string(task) +
                                " bash '" + scripts[0].string() + "' 2>task.err";
    EXPECT_EQ(std::system(command.c_str()), 0) << read_file(m_dir / "task.err");
  }
  EXPECT_EQ(std::system(("cd '" + m_dir.string() + "' && bash '" + scripts[1].string() + "' 2>merge.err").c_str()), 0)
      << read_file(m_dir / "merge.err");
  EXPECT_EQ(read_image(out + ".exr").width, 16);
  for (int i = 1; i <= 5; ++i) EXPECT_FALSE(any_file_named("pwned" + std::to_string(i))) << "a path ran as a command";

  // A newline in -o would end the #SBATCH line: refused, naming the option, nothing written.
  ::setenv("LR_TEST_OUT", (m_dir / "bad\nrm -rf x").c_str(), 1);
  const RunResult newline = run("slurm \"$LR_TEST_SCENE\"" + common + "-o \"$LR_TEST_OUT\"", env);
  EXPECT_EQ(newline.exit_code, 2) << newline.err;
  EXPECT_TRUE(contains(newline.err, "--output")) << newline.err;
  EXPECT_TRUE(contains(newline.err, "\\x0a")) << "the newline shown escaped: " << newline.err;
  EXPECT_EQ(submitted_scripts(m_dir).size(), 2u) << "nothing submitted";
  ::unsetenv("LR_TEST_SCENE");
  ::unsetenv("LR_TEST_OUT");
}

TEST_F(CliOutputs, LensToolsWriteThroughDevicesFifosAndLinks) {
  // A link stays a link; its target gets the file.
  write_file(m_dir / "real.json", "old");
  fs::create_symlink("real.json", m_dir / "link.json");
  const RunResult convert = run("lens convert lenses/dgauss.dat -o link.json");
  EXPECT_EQ(convert.exit_code, 0) << convert.err;
  EXPECT_EQ(file_type("link.json"), mode_t(S_IFLNK));
  EXPECT_TRUE(contains(read_file(m_dir / "real.json"), "\"surfaces\"")) << read_file(m_dir / "real.json");
  // A FIFO stays a FIFO; its reader gets the SVG.
  ASSERT_EQ(::mkfifo((m_dir / "fifo.svg").c_str(), 0666), 0);
  ASSERT_EQ(std::system(("cd '" + m_dir.string() + "' && (timeout 120 cat fifo.svg > fifo_copy.txt &)").c_str()), 0);
  const RunResult draw = run("lens draw dgauss -o fifo.svg");
  EXPECT_EQ(draw.exit_code, 0) << draw.err;
  EXPECT_EQ(file_type("fifo.svg"), mode_t(S_IFIFO));
  for (int i = 0; i < 100 && !contains(read_file(m_dir / "fifo_copy.txt"), "</svg>"); ++i) ::usleep(50000);
  EXPECT_TRUE(contains(read_file(m_dir / "fifo_copy.txt"), "</svg>"));
  // A full device is an error that says so, and stays a device.
  if (!make_full_device("full.svg") || !make_full_device("full.json")) GTEST_SKIP() << "making device nodes needs root";
  for (const char* args : {"lens draw dgauss -o full.svg", "lens plot dgauss --what focus -o full.svg",
                                  "lens convert lenses/dgauss.dat -o full.json"}) {
    SCOPED_TRACE(args);
    const RunResult r = run(args);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_TRUE(contains(r.err, "disk is full")) << r.err;
  }
  EXPECT_EQ(file_type("full.svg"), mode_t(S_IFCHR));
  EXPECT_EQ(file_type("full.json"), mode_t(S_IFCHR));
  // A directory is refused before any work.
  fs::create_directory(m_dir / "folder.svg");
  const RunResult folder = run("lens draw dgauss -o folder.svg");
  EXPECT_EQ(folder.exit_code, 2) << folder.err;
  EXPECT_TRUE(contains(folder.err, "a directory")) << folder.err;
}

TEST_F(CliOutputs, LensInfoShowsControlBytesOfTheFileEscaped) {
  write_file(m_dir / "input_escape.dat",
             "# title \x1b]0;owned\x07 clear \x1b[2J end\n# latin-1 \xe9 and C1 \xc2\x9b\n" + read_file(kLens));
  const RunResult text = run("lens info input_escape.dat --field-rays 0");
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_FALSE(contains(text.out, "\x1b")) << "no raw escape reaches the terminal";
  EXPECT_FALSE(contains(text.out, "\x07"));
  EXPECT_FALSE(contains(text.out, "\xc2\x9b"));
  EXPECT_TRUE(contains(text.out, "\\x1b]0;owned\\x07 clear \\x1b[2J end")) << text.out.substr(0, 400);
  EXPECT_TRUE(contains(text.out, "effective focal length")) << "the rest prints as before";
  const RunResult json = run("lens info input_escape.dat --field-rays 0 --json");
  ASSERT_EQ(json.exit_code, 0) << json.err;
  EXPECT_FALSE(contains(json.out, "\x1b"));
  EXPECT_FALSE(contains(json.out, "\xc2\x9b"));
  EXPECT_FALSE(contains(json.out, "\xe9")) << "a Latin-1 byte leaves as \\u00e9, valid JSON";
}

TEST_F(CliOutputs, CountsAndSecondsOutOfRangeSayMustBePositive) {
  for (const std::string& args : {std::string("scene.gltf --checkpoint 0") + kTiny, std::string("scene.gltf --image 0") + kTiny,
                                  std::string("scene.gltf --image=-3") + kTiny,
                                  std::string("slurm scene.gltf --shards 0 --dry-run") + kTiny}) {
    SCOPED_TRACE(args);
    const RunResult r = run(args);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_TRUE(contains(r.err, "must be positive")) << r.err;
    EXPECT_FALSE(contains(r.err, "17976931")) << "no 309-digit DBL_MAX";
    EXPECT_LT(r.err.size(), 300u) << r.err;
  }
}

}  // namespace
