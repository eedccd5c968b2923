// `lensrender lens info|focus|list|...`: the lens tools.
#pragma once
#include <CLI/CLI.hpp>

namespace lr {

// Adds the `lens` subcommand tree (info, focus, list) to `app` and returns the `lens`
// subcommand, so that other tool families (draw, plot) can add theirs. Each tool runs from
// its CLI11 callback and throws InputError for bad input (main prints it and exits 2).
CLI::App* add_lens_commands(CLI::App& app);

}  // namespace lr
