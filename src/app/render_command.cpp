#include "app/render_command.h"

#include <cstdio>
#include <optional>

#include <tbb/global_control.h>

#include "app/image_writer.h"
#include "app/option_values.h"
#include "app/render_plan.h"
#include "app/render_stats.h"
#include "app/scene_setup.h"
#include "camera/camera_factory.h"
#include "render/renderer.h"

namespace lr {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// "[2/6] film 36.2 mm, stop 8 mm (f/5.9), focus 3.1 m" before each image of a series.
void announce_image(const RenderPlan& plan, size_t index) {
  const PlannedImage& image = plan.images[index];
  if (plan.series() && !plan.options.quiet)
    std::printf("[%zu/%zu] film %s mm, stop %s mm (f/%s), focus %s m\n", index + 1, plan.images.size(),
                format_significant(image.film_mm).c_str(), format_significant(image.stop_mm).c_str(),
                format_significant(image.f_number, 3).c_str(), format_significant(image.focus_m, 4).c_str());
  std::fflush(stdout);
}

// The image's camera: its real lens, or the pinhole / thin lens matched to it.
Camera make_planned_camera(const RenderPlan& plan, const PlannedImage& image, const LoadedScene& loaded) {
  const RealisticCamera real = make_realistic_camera(loaded.world_from_film, image.lens, plan.film(),
                                                     plan.realistic ? plan.sampling : LensSampling::RearElement);
  if (plan.options.camera_model == "pinhole") return make_pinhole_matching(real);
  if (plan.options.camera_model == "thin-lens") return make_thin_lens_matching(real);
  return real;
}

}  // namespace

void run_render_command(const RenderOptions& options, Clock::time_point start) {
  RenderPlan plan = make_render_plan(options);

  std::optional<tbb::global_control> thread_limit;
  if (options.threads > 0) thread_limit.emplace(tbb::global_control::max_allowed_parallelism, size_t(options.threads));
  const auto loaded = load_planned_scene(plan);
  focus_planned_images(plan, *loaded);

  RunWriter writer(plan);
  RunStats run;
  run.triangles = loaded->scene.stats.triangles;
  for (size_t i = 0; i < plan.images.size(); ++i) {
    const PlannedImage& image = plan.images[i];
    announce_image(plan, i);
    const Camera camera = make_planned_camera(plan, image, *loaded);
    if (i == 0) writer.write_ray_dump(image);
    const double cpu_before_s = process_cpu_seconds();
    const RenderResult result = render_image(*loaded->accel, camera, plan.settings);
    run.add({result.stats, process_cpu_seconds() - cpu_before_s});
    writer.write_image(image, result.image, result.stats);
  }
  writer.write_contact_sheet();

  run.wall_s = seconds_since(start);
  if (!options.stats_path.empty()) writer.write_stats(make_stats_json(plan, run));
  writer.commit();
  if (!options.quiet) print_summary_line(plan, run, writer.listed_files());
}

}  // namespace lr
