// `lensrender lens info|focus|list|...`: the lens tools.
#pragma once
#include <CLI/CLI.hpp>

namespace lr {

// Adds the `lens` subcommand tree to `app`. Each tool runs from its CLI11 callback and
// throws InputError for bad input (main prints it and exits 2).
void add_lens_commands(CLI::App& app);

}  // namespace lr
