// `lensrender slurm SCENE [render options] --shards N [--partition P] [--time T] [--mem M]
// [--dry-run]`: renders on a Slurm cluster. Plans the run as `render` does (every option
// validated, nothing rendered), then writes and submits with sbatch
//  - a job array with one task per missing shard of each image of the series, each running
//    `lensrender render ... --image I --shard K/N --resume`, and
//  - a merge job that runs `lensrender merge` once every task succeeded (--dependency=afterok).
// Re-running the same command submits only the shards that are missing or incomplete (an
// incomplete one resumes), then the merge. Paths in the scripts are absolute: the
// executable, scene, lens and output folder must be on storage that every node sees.
#pragma once
#include <string>

#include "app/cli_fwd.h"

#include "app/options.h"

namespace lr {

struct SlurmOptions {
  int shards = 0;
  std::string partition, time, mem;
  bool dry_run = false;
};

// Throws InputError for bad input (exit 2) and when sbatch is missing or refuses a script.
void run_slurm_command(const RenderOptions& render, const SlurmOptions& slurm);

void add_slurm_command(CLI::App& app);

}  // namespace lr
