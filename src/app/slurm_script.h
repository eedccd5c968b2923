// The two job scripts `lensrender slurm` submits (slurm_command.h), as text. Every value that
// comes from the user (paths, options) reaches a compute node's shell through them, so
// (issue 25: a newline in -o ran the rest of the line as a command, twice):
//  - in commands, every value is one single-quoted word (shell_quoted), whatever its bytes;
//  - `#SBATCH` lines are read by sbatch, not the shell, and end at a newline whatever the
//    quoting, so a value bound for one (the log path) must hold no control character:
//    InputError naming the option otherwise. sbatch reads a double- or single-quoted value
//    as one argument (spaces included) and `%%` as a literal `%` (its file name patterns);
//    a log path with both kinds of quote, or a backslash, cannot be written and is refused.
// The job name is made of the output's file name with anything but [A-Za-z0-9._-] as '_'.
#pragma once
#include <string>
#include <string_view>
#include <vector>

namespace lr {

struct SlurmScriptTask {
  int image = 1;  // 1-based, as --image takes it
  int shard = 1;
};

// What the scripts say; paths absolute.
struct SlurmJob {
  std::string executable;
  std::string output;  // -o of the tasks and the merge (an absolute base)
  std::vector<std::string> render_arguments;  // run_identity.h render_arguments
  std::vector<std::string> shard_files;       // every shard of every image, for the merge
  std::vector<SlurmScriptTask> tasks;         // the shards still to render (at least one)
  int shards = 1;                             // N of --shard K/N
  int threads = 0;                            // --threads (and --cpus-per-task); 0: not given
  double checkpoint_s = 0;                    // --checkpoint [s]; 0: not given
  bool contact_sheet = true;
  std::string partition, time, mem;  // sbatch options; empty: not given
};

// `value` as one shell word in single quotes ('\'' for a quote). InputError naming `option`
// for a NUL byte, which no shell word can hold.
std::string shell_quoted(std::string_view value, const std::string& option);

// The job array (one task per SlurmJob::tasks entry) and the merge job. InputError naming
// the option for a value that cannot be written (see above).
std::string make_render_script(const SlurmJob& job);
std::string make_merge_script(const SlurmJob& job);

}  // namespace lr
