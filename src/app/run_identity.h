// What makes two renders the same run: the render options that change the image's samples,
// the contents of the scene file and every file it reads, of the lens and environment
// files, and the program version. Shards and
// checkpoints carry it (as readable fields and a hash) so that `merge` and `--resume` refuse
// parts of different runs, naming what differs; `slurm` rebuilds the task command lines from
// the same table of options.
#pragma once
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "app/options.h"

namespace lr {

struct RenderPlan;

struct RunIdentity {
  // ("--spp", "16"), ("scene file", "fnv1a64:..."), ... sorted by name.
  std::vector<std::pair<std::string, std::string>> fields;
  std::string hash;  // hex digest of all fields
};

// Hashes the scene file, the files it read (plan.scene_files: set once the scene is loaded),
// the lens and the --env image file (their bytes).
RunIdentity make_run_identity(const RenderPlan& plan);
// The fields (sorted here) and their hash, e.g. when read back from a file.
RunIdentity make_run_identity(std::vector<std::pair<std::string, std::string>> fields);

// "--spp (16 in a.exr, 32 in b.exr)" for the first field that differs; nullopt when none does.
std::optional<std::string> describe_difference(const RunIdentity& a, const std::string& a_name, const RunIdentity& b,
                                               const std::string& b_name);

// The command-line arguments that reproduce the plan's run on another machine: every option of
// the identity table that was given, paths made absolute, the scene last.
std::vector<std::string> render_arguments(const RenderPlan& plan);

// Every render option's long name, in or out of the identity (for a test that no option is
// forgotten): the options of the identity table and the ones that do not change the samples.
std::vector<std::string> identity_option_names();
std::vector<std::string> non_identity_option_names();

}  // namespace lr
