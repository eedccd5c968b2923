// `lensrender [render] [options] SCENE`: validates every option, loads the scene and its
// BVH once, renders one image or a sweep series, writes images with metadata, a contact
// sheet for a series, optional --stats JSON, and prints a summary line. The steps, in order:
// make_render_plan (render_plan.h) -> load_planned_scene, focus_planned_images
// (scene_setup.h) -> render each planned image -> RunWriter (image_writer.h) ->
// make_stats_json, print_summary_line (render_stats.h).
#pragma once
#include <chrono>

#include "app/options.h"

namespace lr {

// Throws InputError for bad input (main prints it and exits 2); any other exception is a
// failure (exit 1). Files this run wrote are removed again when it throws. `start` is the
// program start, for wall_s.
void run_render_command(const RenderOptions& options, std::chrono::steady_clock::time_point start);

}  // namespace lr
