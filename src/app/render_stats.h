// The render command's figures: the --stats JSON document and the summary line.
#pragma once
#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "app/render_plan.h"
#include "render/renderer.h"

namespace lr {

// User + system CPU time of the whole process, all threads: on a shared machine, samples per
// CPU second say more about the renderer than samples per wall-clock second.
double process_cpu_seconds();

struct ImageStats {
  RenderStats stats;
  double render_cpu_s = 0;
  double render_start_s = 0;  // wall time from the run's start (main's entry in the CLI) to the renderer's call
};

struct RunStats {
  std::vector<ImageStats> images;  // plan order
  RenderStats total;
  double wall_s = 0;       // program start to the end of the render
  uint64_t triangles = 0;  // of the scene
  double resident_mb_before_scene = 0;  // before the scene is loaded (startup.h)
  void add(const ImageStats& image);
};

// The --stats document: run totals at the top level (the keys scripts read), then one entry
// per image of the series with its settings and its own figures.
std::string make_stats_json(const RenderPlan& plan, const RunStats& run);

// "lensrender: 1.2 s wall (1.0 s rendering), ... wrote FILES" on stdout.
void print_summary_line(const RenderPlan& plan, const RunStats& run, const std::vector<std::string>& files);

}  // namespace lr
