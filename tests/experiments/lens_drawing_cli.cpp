// `lens draw` and `lens plot` as a stand-alone program with the same command line as
// `lensrender lens draw|plot ...`, so the SVG tests need only the lens library.
#include <cstdio>

#include <CLI/CLI.hpp>

#include "app/lens_drawing_commands.h"
#include "core/error.h"

int main(int argc, char** argv) {
  CLI::App app{"lens drawings (test driver)"};
  CLI::App* lens = app.add_subcommand("lens", "lens tools");
  lens->require_subcommand(1);
  lr::add_lens_drawing_commands(*lens);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const lr::InputError& e) {
    std::fprintf(stderr, "lensrender: %s\n", e.what());
    return 2;
  }
  return 0;
}
