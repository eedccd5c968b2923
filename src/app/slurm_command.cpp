#include "app/slurm_command.h"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <vector>

#include <CLI/CLI.hpp>

#include "app/output_files.h"
#include "app/partial_render_file.h"
#include "app/render_plan.h"
#include "app/run_identity.h"
#include "app/scene_setup.h"
#include "app/slurm_script.h"
#include "core/error.h"

extern char** environ;

namespace lr {
namespace fs = std::filesystem;

namespace {

struct SlurmRun {
  RenderPlan plan;
  RunIdentity identity;
  std::string executable;
  std::string output;                    // absolute -o
  std::vector<std::string> shard_files;  // every shard of every image
  std::vector<SlurmScriptTask> missing;
};

std::string absolute(const std::string& path) { return fs::absolute(path).lexically_normal().string(); }

void check_options(const RenderOptions& r, const SlurmOptions& s) {
  if (s.shards < 1) throw InputError::for_option("--shards", "required: the number of shards per image (1 or more)");
  if (!r.shard.empty()) throw InputError::for_option("--shard", "lensrender slurm gives each task its shard; use --shards N");
  if (r.image != 0) throw InputError::for_option("--image", "lensrender slurm renders every image of the series");
  if (r.resume) throw InputError::for_option("--resume", "lensrender slurm tasks always resume what a task left");
}

// Which shards exist complete (skipped), exist incomplete (resumed) or are missing.
SlurmRun plan_slurm_run(const RenderOptions& r, const SlurmOptions& s) {
  RenderOptions options = r;
  options.shard = "1/" + std::to_string(s.shards);  // validates N against --spp
  options.output = absolute(r.output.empty() ? "out/" + fs::path(r.scene).stem().string() : r.output);
  SlurmRun run{make_render_plan(options), {}, fs::canonical("/proc/self/exe").string(), options.output, {}, {}};
  // The identity hashes what the scene reads, as the tasks' will: the scene is loaded once here.
  find_scene_files(run.plan);
  run.identity = make_run_identity(run.plan);
  for (const PlannedImage& image : run.plan.images)
    for (int k = 1; k <= s.shards; ++k) {
      const std::string path = shard_path(run.output, image.point.file_suffix, k, s.shards);
      run.shard_files.push_back(path);
      std::error_code ec;
      if (fs::exists(path, ec)) {
        const PartialRender part = read_partial_render(path);
        if (const auto difference = describe_difference(run.identity, "this command", part.identity, path))
          throw InputError::for_option("--output", "'" + path + "' is a shard of another run: " + *difference +
                                                       " differs; remove it or choose another --output");
        if (part.complete()) continue;
      }
      run.missing.push_back({image.index + 1, k});
    }
  return run;
}

SlurmJob describe_job(const SlurmRun& run, const SlurmOptions& s) {
  const RenderOptions& o = run.plan.options;
  return {.executable = run.executable,
          .output = run.output,
          .render_arguments = render_arguments(run.plan),
          .shard_files = run.shard_files,
          .tasks = run.missing,
          .shards = s.shards,
          .threads = o.threads,
          .checkpoint_s = o.checkpoint_s,
          .contact_sheet = o.contact_sheet,
          .partition = s.partition,
          .time = s.time,
          .mem = s.mem};
}

// Runs `sbatch --parsable [extra] SCRIPT`; returns the job id it prints.
std::string sbatch(const std::string& script_path, const std::vector<std::string>& extra) {
  std::vector<std::string> args = {"sbatch", "--parsable"};
  args.insert(args.end(), extra.begin(), extra.end());
  args.push_back(script_path);
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  int out[2];
  if (::pipe(out) != 0) throw std::runtime_error("cannot create a pipe for sbatch");
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, out[1], 1);
  posix_spawn_file_actions_addclose(&actions, out[0]);
  pid_t pid = 0;
  const int spawned = posix_spawnp(&pid, "sbatch", &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(out[1]);
  std::string printed;
  char buffer[256];
  for (ssize_t n; spawned == 0 && (n = ::read(out[0], buffer, sizeof buffer)) > 0;) printed.append(buffer, size_t(n));
  ::close(out[0]);
  if (spawned != 0) throw InputError::for_option("slurm", "cannot run sbatch (is Slurm installed and on PATH?)");
  int status = 0;
  ::waitpid(pid, &status, 0);
  const std::string id = printed.substr(0, printed.find_first_of(";\n"));
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || id.empty())
    throw InputError::for_option("slurm", "sbatch refused '" + script_path + "' (its message is above)");
  return id;
}

void write_script(const std::string& path, const std::string& text) {
  fs::create_directories(fs::path(path).parent_path());
  write_text_atomically(path, text);
  fs::permissions(path, fs::perms::owner_exec | fs::perms::group_exec, fs::perm_options::add);
}

}  // namespace

void run_slurm_command(const RenderOptions& r, const SlurmOptions& s) {
  check_options(r, s);
  const SlurmRun run = plan_slurm_run(r, s);
  const size_t total = run.shard_files.size();
  const std::string render_path = run.output + ".slurm-render.sh", merge_path = run.output + ".slurm-merge.sh";
  const SlurmJob job = describe_job(run, s);
  const std::string render = run.missing.empty() ? "" : make_render_script(job), merge = make_merge_script(job);
  if (s.dry_run) {
    // For the terminal: a path's control bytes (quoted in the scripts) as \xNN.
    std::printf("%s", printable_text("# " + std::to_string(run.missing.size()) + " of " + std::to_string(total) +
                                     " shards to render; " + render_path + " would be submitted with sbatch --parsable:\n" +
                                     render + "# then " + merge_path + ", with --dependency=afterok on the array:\n" + merge)
                          .c_str());
    return;
  }
  std::string array_id;
  if (!render.empty()) {
    write_script(render_path, render);
    array_id = sbatch(render_path, {});
  }
  write_script(merge_path, merge);
  const std::string merge_id = sbatch(merge_path, array_id.empty() ? std::vector<std::string>{}
                                                                   : std::vector<std::string>{"--dependency=afterok:" + array_id});
  if (array_id.empty())
    std::printf("lensrender slurm: all %zu shards are done; submitted merge job %s\n", total,
                printable_inline(merge_id).c_str());
  else
    std::printf(
        "lensrender slurm: submitted job array %s (%zu of %zu shards) and merge job %s (after the array succeeds)\n",
        printable_inline(array_id).c_str(), run.missing.size(), total, printable_inline(merge_id).c_str());
  // The job ids are what sbatch printed: escaped like the paths.
  std::printf(
      "  follow: squeue -j %s%s; logs: %s.slurm-*.log; result: %s (the same command again resubmits what failed)\n",
      printable_inline(array_id.empty() ? "" : array_id + ",").c_str(), printable_inline(merge_id).c_str(),
      printable_inline(run.output).c_str(),
      printable_inline(run.plan.series() ? run.output + "_*" : output_paths_for(run.output, "").front()).c_str());
  std::fflush(stdout);
}

void add_slurm_command(CLI::App& app) {
  auto render = std::make_shared<RenderOptions>();
  auto slurm = std::make_shared<SlurmOptions>();
  CLI::App* cmd = app.add_subcommand("slurm",
                                     "Render on a Slurm cluster: a job array of shards (one task per shard per image) "
                                     "and a merge job after it; the executable, scene and lens must be on shared storage");
  add_render_options(*cmd, *render);
  const std::string group = "Slurm";
  cmd->add_option("--shards", slurm->shards, "Shards per image (tasks of the job array per image)")
      ->required()
      ->check(positive_whole_number())
      ->group(group);
  cmd->add_option("--partition", slurm->partition, "sbatch --partition")->default_str("the cluster's default")->group(group);
  cmd->add_option("--time", slurm->time, "sbatch --time: limit per task, e.g. 2:00:00")->default_str("the partition's")->group(group);
  cmd->add_option("--mem", slurm->mem, "sbatch --mem: memory per task, e.g. 4G")->default_str("the partition's")->group(group);
  cmd->add_flag("--dry-run", slurm->dry_run, "Print the two scripts instead of submitting them")->group(group);
  cmd->callback([render, slurm] { run_slurm_command(*render, *slurm); });
}

}  // namespace lr
