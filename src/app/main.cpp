// lensrender: parse, validate, run one command, report (../shared/DESIGN.md §2).
// Exit codes: 0 success, 2 bad input or usage (an InputError or a CLI11 parse error),
// 1 any other failure, 128 + signal after SIGINT (130) or SIGTERM (143). Temporary outputs
// are removed on every failure path. Messages echo user input escaped and cut
// (printable_message), so no binary or escape sequence reaches the terminal.
#include <chrono>
#include <cstdio>
#include <exception>
#include <memory>

#include <CLI/CLI.hpp>

#include "app/config_file.h"
#include "app/interrupts.h"
#include "app/lens_commands.h"
#include "app/lens_drawing_commands.h"
#include "app/merge_command.h"
#include "app/options.h"
#include "app/render_command.h"
#include "app/slurm_command.h"
#include "app/startup.h"
#include "core/error.h"
#include "io/image_io.h"

int main(int argc, char** argv) {
  const auto start = std::chrono::steady_clock::now();
  lr::note_main_entry();
  lr::start_watching_interrupts();
  CLI::App app{"lensrender " LR_VERSION
               ": a path tracer whose camera is a real lens (Kolb, Mitchell, Hanrahan 1995).\n"
               "  lensrender [render] [OPTIONS] SCENE      render a glTF/OBJ scene through a lens\n"
               "  lensrender lens info|focus|list|draw|plot lens tools\n"
               "  lensrender merge SHARD... -o BASE        merge the shards of a render (--shard K/N)\n"
               "  lensrender slurm SCENE --shards N ...    render on a Slurm cluster (job array + merge job)\n"
               "Writes OUT.exr (linear film irradiance, metadata) and OUT.png (sRGB); list or range values\n"
               "of --film/--focus/--aperture/--fstop render a series. The summary line goes to stdout."};
  app.set_version_flag("--version", LR_VERSION);
  app.set_config("--config", "", "Read options from a TOML file (key = value, one per line; e.g. spp = 4)");
  app.allow_config_extras(CLI::config_extras_mode::error);  // an unknown key is an error, not ignored
  app.config_formatter(std::make_shared<lr::StrictTomlConfig>(app));  // before the subcommands copy it
  app.require_subcommand(0, 1);

  // The render options exist at the top level (the usage line) and under `render` (the same
  // command spelled out), bound to the same variables.
  lr::RenderOptions options;
  lr::add_render_options(app, options);
  CLI::App* render = app.add_subcommand("render", "Render a scene (the same as giving the options without 'render')");
  lr::add_render_options(*render, options);
  render->fallthrough();  // `lensrender render --config run.toml ...`
  lr::add_lens_drawing_commands(*lr::add_lens_commands(app));
  lr::add_merge_command(app);
  lr::add_slurm_command(app);

  try {
    try {
      app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
      return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
      return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
      return app.exit(e);
    } catch (const CLI::ParseError& e) {
      std::fprintf(stderr, "lensrender: %s\nRun with --help for more information.\n", lr::printable_message(e.what()).c_str());
      return 2;
    }
    // Lens tools run from their own callbacks during parse; otherwise this is a render.
    const bool other_command = !app.get_subcommands().empty() && app.get_subcommands().front() != render;
    if (!other_command) lr::run_render_command(options, start);
    return 0;
  } catch (const lr::Interrupted& e) {
    lr::remove_registered_temporaries();
    std::fprintf(stderr, "lensrender: %s; what was rendered is written\n", e.what());
    return 128 + e.signal_number;
  } catch (const lr::InputError& e) {
    lr::remove_registered_temporaries();
    // From its parts, not what(): a NUL byte of the input would end what() early.
    const std::string where = e.location().to_string();
    std::fprintf(stderr, "lensrender: %s\n",
                 lr::printable_message(where + (where.empty() ? "" : ": ") + e.message()).c_str());
    return 2;
  } catch (const std::exception& e) {
    lr::remove_registered_temporaries();
    std::fprintf(stderr, "lensrender: error: %s\n", lr::printable_message(e.what()).c_str());
    return 1;
  }
}
