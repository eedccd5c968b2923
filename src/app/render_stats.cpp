#include "app/render_stats.h"

#include <sys/resource.h>

#include <cmath>
#include <cstdio>

#include "app/json_text.h"
#include "app/option_values.h"
#include "app/startup.h"
#include "core/progress.h"

namespace lr {

namespace {

void add_stats_fields(std::string& json, const RenderStats& s, double render_cpu_s, const std::string& indent) {
  auto field = [&](const std::string& key, double value) {
    json += indent + "\"" + key + "\": " + (std::isfinite(value) ? format_significant(value, 9) : std::string("null")) + ",\n";
  };
  const double render_s = s.render_s;
  field("render_s", render_s);
  field("render_cpu_s", render_cpu_s);
  field("samples_per_cpu_s", render_cpu_s > 0 ? double(s.camera_samples) / render_cpu_s : 0);
  field("camera_samples", double(s.camera_samples));
  field("camera_rays_passed", double(s.camera_rays_passed));
  field("scene_rays", double(s.scene_rays));
  field("samples_per_s", render_s > 0 ? double(s.camera_samples) / render_s : 0);
  field("rays_per_s", render_s > 0 ? double(s.scene_rays) / render_s : 0);
  field("lens_survival", s.lens_survival());
  field("lens_survival_center", s.lens_survival_at(0.0));
  field("lens_survival_50", s.lens_survival_at(0.5));
  field("lens_survival_100", s.lens_survival_at(1.0));
  field("camera_joins", double(s.camera_joins));
  field("camera_joins_passed", double(s.camera_joins_passed));
  field("nonfinite_samples", double(s.nonfinite_samples));
  field("out_of_range_samples", double(s.out_of_range_samples));
}

std::string per_image_entry(const PlannedImage& image, const ImageStats& stats) {
  // The image, else its shard; neither when the Python module renders to arrays only.
  const std::string& file = image.outputs.empty() ? image.part_path : image.outputs.front();
  std::string json = "    {\n      \"file\": " + (file.empty() ? std::string("null") : json_string(file)) + ",\n";
  json += "      \"film_distance_mm\": " + format_significant(image.film_mm, 9) + ",\n";
  json += "      \"stop_diameter_mm\": " + format_significant(image.stop_mm, 9) + ",\n";
  json += "      \"f_number\": " + format_significant(image.f_number, 9) + ",\n";
  json += "      \"focus_distance_m\": " + (std::isfinite(image.focus_m) ? format_significant(image.focus_m, 9) : "null") + ",\n";
  std::string fields;
  add_stats_fields(fields, stats.stats, stats.render_cpu_s, "      ");
  fields.resize(fields.size() - 2);  // drop the last ",\n"
  return json + fields + "\n    }";
}

}  // namespace

double process_cpu_seconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  auto seconds = [](const timeval& t) { return double(t.tv_sec) + 1e-6 * double(t.tv_usec); };
  return seconds(usage.ru_utime) + seconds(usage.ru_stime);
}

void RunStats::add(const ImageStats& image) {
  images.push_back(image);
  total += image.stats;
}

std::string make_stats_json(const RenderPlan& plan, const RunStats& run) {
  const RenderOptions& o = plan.options;
  double total_cpu_s = 0;
  for (const auto& image : run.images) total_cpu_s += image.render_cpu_s;
  std::string json = "{\n";
  json += "  \"wall_s\": " + format_significant(run.wall_s, 9) + ",\n";
  json += "  \"cpu_s\": " + format_significant(process_cpu_seconds(), 9) + ",\n";
  // Start-up (issue 22): CPU time before main (the dynamic loader and static constructors),
  // resident memory at main and before the scene, wall time from main to the first image's
  // render (options, scene, BVH, camera and exit-pupil tables).
  auto number_or_null = [](double v) { return std::isfinite(v) ? format_significant(v, 9) : std::string("null"); };
  json += "  \"cpu_s_before_main\": " + number_or_null(cpu_s_before_main()) + ",\n";
  json += "  \"rss_mb_at_main\": " + number_or_null(resident_mb_at_main()) + ",\n";
  json += "  \"rss_mb_before_scene\": " + number_or_null(run.resident_mb_before_scene) + ",\n";
  json += "  \"first_render_start_s\": " + number_or_null(run.images.empty() ? NAN : run.images.front().render_start_s) + ",\n";
  add_stats_fields(json, run.total, total_cpu_s, "  ");
  json += "  \"images\": " + std::to_string(plan.images.size()) + ",\n";
  json += "  \"width\": " + std::to_string(plan.width) + ",\n  \"height\": " + std::to_string(plan.height) + ",\n";
  json += "  \"spp\": " + std::to_string(o.spp) + ",\n  \"max_depth\": " + std::to_string(o.max_depth) + ",\n";
  json += "  \"threads\": " + std::to_string(o.threads) + ",\n";
  json += "  \"triangles\": " + std::to_string(run.triangles) + ",\n";
  json += "  \"camera_model\": " + json_string(o.camera_model) + ",\n";
  json += "  \"lens_sampling\": " + json_string(plan.realistic ? o.lens_sampling : "none") + ",\n";
  json += "  \"lens\": " + json_string(plan.lens_path) + ",\n";
  json += "  \"per_image\": [\n";
  for (size_t i = 0; i < run.images.size(); ++i)
    json += per_image_entry(plan.images[i], run.images[i]) + (i + 1 < run.images.size() ? ",\n" : "\n");
  return json + "  ]\n}\n";
}

void print_summary_line(const RenderPlan& plan, const RunStats& run, const std::vector<std::string>& files) {
  const RenderStats& total = run.total;
  const double samples_per_s = total.render_s > 0 ? double(total.camera_samples) / total.render_s : 0;
  const double rays_per_s = total.render_s > 0 ? double(total.scene_rays) / total.render_s : 0;
  std::string listed;
  if (files.size() > 3) {
    listed = std::to_string(files.size()) + " files (" + output_base(plan.output) + "_*)";
  } else {
    for (const auto& f : files) listed += (listed.empty() ? "" : ", ") + f;
  }
  // Survival by film radius (issue 4): bins of 5% of the half-diagonal at the centre, at
  // half-way and at the corner, where rear-element sampling wastes the most rays.
  std::string by_radius;
  if (total.camera_joins > 0) {
    // Light tracing (issue 21): no camera rays; the share of joins to the camera that
    // passed the lens and landed on the film.
    char buf[96];
    std::snprintf(buf, sizeof buf, " (light tracing: %.1f%% of camera joins passed)",
                  100.0 * double(total.camera_joins_passed) / double(total.camera_joins));
    by_radius = buf;
  } else if (plan.realistic) {
    char buf[96];
    std::snprintf(buf, sizeof buf, " (centre %.1f%%, 50%% %.1f%%, corner %.1f%%)", 100.0 * total.lens_survival_at(0.0),
                  100.0 * total.lens_survival_at(0.5), 100.0 * total.lens_survival_at(1.0));
    by_radius = buf;
  }
  std::printf("lensrender: %s wall (%s rendering), %s M samples/s, %s Mrays/s, lens survival %.1f%%%s; wrote %s\n",
              format_duration(run.wall_s).c_str(), format_duration(total.render_s).c_str(),
              format_significant(samples_per_s * 1e-6, 3).c_str(), format_significant(rays_per_s * 1e-6, 3).c_str(),
              100.0 * total.lens_survival(), by_radius.c_str(), printable_inline(listed).c_str());
  std::fflush(stdout);
}

}  // namespace lr
