// `lensrender [render] [options] SCENE`: validates every option, loads the scene and its
// BVH once, renders one image or a sweep series, writes images with metadata, a contact
// sheet for a series, optional --stats JSON, and prints a summary line. The steps, in order:
// make_render_plan (render_plan.h) -> load_planned_scene, focus_planned_images
// (scene_setup.h) -> render each planned image -> RunWriter (image_writer.h) ->
// make_stats_json, print_summary_line (render_stats.h).
// The same run serves the Python module (src/python) through run_render and its hooks.
#pragma once
#include <atomic>
#include <chrono>
#include <functional>
#include <string>
#include <vector>

#include "app/options.h"
#include "app/render_plan.h"
#include "app/render_stats.h"

namespace lr {

// What a caller other than the CLI changes in the run.
struct RenderRunHooks {
  // Stops the render between passes when set (Python's Ctrl-C); null: SIGINT and SIGTERM
  // stop it (interrupts.h), as on the command line.
  const std::atomic<bool>* stop = nullptr;
  // The fraction of the run's tile passes done, called from the worker threads (cheap and
  // thread-safe).
  std::function<void(double fraction)> progress;
  // Each image of the run once rendered (complete, or stopped early), before its files are
  // written, with its --stats figures; called on the thread that runs the render.
  std::function<void(const RenderPlan& plan, const PlannedImage& image, const RenderState& state, const ImageStats& stats)>
      rendered;
  ImageFiles image_files = ImageFiles::Written;
};

struct RenderRun {
  RenderPlan plan;
  RunStats stats;
  std::vector<std::string> listed_files;  // for the summary line
  std::string stats_json;                 // the --stats document (also without --stats)
  bool stopped = false;  // by a signal or hooks.stop: what was rendered is written, the rest is not run
};

// The render command without its summary line. Throws InputError for bad input (main prints
// it and exits 2); any other exception is a failure (exit 1). `start` is the program start,
// for wall_s.
RenderRun run_render(const RenderOptions& options, std::chrono::steady_clock::time_point start,
                     const RenderRunHooks& hooks = {});

// run_render, then Interrupted after a signal, else the summary line.
void run_render_command(const RenderOptions& options, std::chrono::steady_clock::time_point start);

}  // namespace lr
