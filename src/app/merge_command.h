// `lensrender merge SHARD... -o BASE`: adds the exact sums of the shards of a render (or of
// every image of a series) and writes the final images, bit for bit those a single process
// would have written, and the contact sheet of a series. Refuses shards of different runs
// (naming the option that differs), reports every missing, duplicate or incomplete sample
// range, and writes nothing unless every image is complete.
#pragma once
#include <string>
#include <vector>

#include "app/cli_fwd.h"

namespace lr {

struct MergeOptions {
  std::vector<std::string> shards;
  std::string output;
  bool contact_sheet = true;
  bool quiet = false;
};

// Throws InputError for bad input (exit 2); files it wrote are removed again when it throws.
void run_merge_command(const MergeOptions& options);

// Adds the `merge` subcommand, which runs from its callback.
void add_merge_command(CLI::App& app);

}  // namespace lr
