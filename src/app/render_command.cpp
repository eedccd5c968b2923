#include "app/render_command.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <optional>

#include <tbb/global_control.h>

#include "app/image_writer.h"
#include "app/interrupts.h"
#include "app/memory_budget.h"
#include "app/option_values.h"
#include "app/partial_render_file.h"
#include "app/render_plan.h"
#include "app/render_stats.h"
#include "app/run_identity.h"
#include "app/scene_setup.h"
#include "app/startup.h"
#include "camera/camera_factory.h"
#include "core/error.h"
#include "render/renderer.h"

namespace lr {
namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// "[2/6] film 36.2 mm, stop 8 mm (f/5.9), focus 3.1 m" before each image of a series.
void announce_image(const RenderPlan& plan, const PlannedImage& image) {
  if (plan.series() && !plan.options.quiet)
    std::printf("[%d/%d] film %s mm, stop %s mm (f/%s), focus %s m\n", image.index + 1, plan.series_images,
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

// The real lens the AOVs measure with (Z's film plane, coc, --aov-camera pinhole's match)
// when the render's camera is a matched pinhole or thin lens; null when it is the lens.
std::optional<RealisticCamera> make_aov_lens(const RenderPlan& plan, const PlannedImage& image, const LoadedScene& loaded) {
  if (!plan.settings.aovs.any() || plan.realistic) return std::nullopt;
  return make_realistic_camera(loaded.world_from_film, image.lens, plan.film(), LensSampling::RearElement);
}

// The image's render state: nothing rendered, or with --resume what its partial render file
// holds (when it exists and belongs to this run).
RenderState start_render_state(const RenderPlan& plan, const PlannedImage& image, const RunIdentity* identity) {
  RenderState state = make_render_state(plan.settings, image.range);
  std::error_code ec;
  if (!plan.options.resume || image.part_path.empty() || !fs::exists(image.part_path, ec)) return state;
  const PartialRender part = read_partial_render(image.part_path);
  if (const auto difference = describe_difference(*identity, "this command", part.identity, image.part_path))
    throw InputError::for_option("--resume", "'" + image.part_path + "' is from another run: " + *difference + " differs");
  if (part.range != image.range || part.image != image.index)
    throw InputError::for_option("--resume", "'" + image.part_path + "' holds other samples or another image of the series");
  add_partial_render_sums(image.part_path, state.film.sums(), 0, state.film.sums().height());
  state.tile_samples = part.tile_samples;
  state.stats = part.stats;
  return state;
}

// Everything a run shares between its images.
struct RunContext {
  const RenderPlan& plan;
  const LoadedScene& loaded;
  RunWriter& writer;
  const RunIdentity* identity;  // when the run writes or reads partial render files
  int* black_images;            // complete images in which every pixel is 0
  const RenderRunHooks& hooks;
  Clock::time_point start;      // the run's start: main's entry in the CLI
  bool stopped() const { return hooks.stop ? hooks.stop->load() : interrupt_signal() != 0; }
};

// Read from the exact sums, without developing another copy of the image.
bool every_pixel_black(const RenderState& state) {
  const auto pixels = state.film.sums().pixels();
  const FixedSum zero{};
  return std::all_of(pixels.begin(), pixels.end(),
                     [&](const PixelSums& p) { return p.r == zero && p.g == zero && p.b == zero; });
}

// A scene that has light, yet none of it reaches the camera: its emitters and environment
// are outside closed geometry (a sky box hiding --env), or face away from everything seen.
void warn_camera_sees_no_light(const LoadedScene& loaded) {
  std::fprintf(stderr,
               "warning: %s: the camera sees no light (every pixel is 0): the scene's lights and environment do "
               "not reach what it sees; put an emitter inside the closed geometry (an emissive material, a "
               "KHR_lights_punctual light, MTL Ke), make the enclosure KHR_materials_unlit, or remove it so that "
               "--env lights the scene\n",
               printable_message(loaded.scene.path).c_str());
}

void write_checkpoint(const RunContext& run, const PlannedImage& image, const RenderState& state) {
  fs::create_directories(fs::absolute(image.part_path).parent_path());
  write_partial_render(image.part_path, describe_partial_render(run.plan, image, state, *run.identity), state.film.sums());
}

// Renders one image (or its shard) and writes it; returns its figures. After an interrupt
// it writes what it has: the checkpoint when checkpointing, else the image (or shard) with
// the samples done so far, unless there are none.
ImageStats render_and_write(const RunContext& run, const PlannedImage& image, size_t position) {
  const RenderPlan& plan = run.plan;
  announce_image(plan, image);
  const Camera camera = make_planned_camera(plan, image, run.loaded);
  const std::optional<RealisticCamera> aov_lens = make_aov_lens(plan, image, run.loaded);
  if (position == 0) run.writer.write_ray_dump(image);
  RenderState state = start_render_state(plan, image, run.identity);
  // From here until this image's files are written, a first signal stops the render and
  // saves what it has; before (loading, pupil tables) it ends the process at once.
  std::optional<InterruptListener> interrupts;
  if (!run.hooks.stop) interrupts.emplace();
  RenderControl control;
  control.stop = run.hooks.stop ? run.hooks.stop : &interrupts->stop();
  if (run.hooks.progress)
    control.progress = [&, images = double(plan.images.size())](double fraction) {
      run.hooks.progress((double(position) + fraction) / images);
    };
  if (plan.options.checkpoint_s > 0) {
    control.checkpoint_interval_s = plan.options.checkpoint_s;
    control.checkpoint = [&](const RenderState& s) { write_checkpoint(run, image, s); };
  }
  const double render_start_s = seconds_since(run.start);
  const double cpu_before_s = process_cpu_seconds();
  render_passes(*run.loaded.accel, camera, plan.settings, state, control, aov_lens ? &*aov_lens : nullptr);
  const ImageStats stats{state.stats, process_cpu_seconds() - cpu_before_s, render_start_s};
  if (run.hooks.rendered) run.hooks.rendered(plan, image, state, stats);
  if (state.complete() && every_pixel_black(state)) ++*run.black_images;
  const bool checkpointing = plan.options.checkpoint_s > 0 && !image.part_path.empty();
  if (!state.complete() && checkpointing) {
    write_checkpoint(run, image, state);
  } else if (state.max_tile_samples() == 0) {
    // Interrupted before any sample: nothing to write.
  } else if (plan.shard) {
    run.writer.write_shard(image, state, *run.identity);
  } else if (!image.outputs.empty()) {
    run.writer.write_image(image, state);
    // A finished image keeps a complete checkpoint until the whole run is done, so that a
    // resumed series does not render it again.
    if (checkpointing) write_checkpoint(run, image, state);
  }
  return stats;
}

void remove_checkpoints(const RenderPlan& plan) {
  if (plan.shard) return;  // a shard file is the result, not a checkpoint
  for (const PlannedImage& image : plan.images) {
    std::error_code ec;
    if (!image.part_path.empty()) fs::remove(image.part_path, ec);
  }
}

}  // namespace

RenderRun run_render(const RenderOptions& options, Clock::time_point start, const RenderRunHooks& hooks) {
  RenderRun result;
  result.plan = make_render_plan(options, hooks.image_files);
  RenderPlan& plan = result.plan;
  // Here, not in the plan: `slurm` plans on a login node, whose limits are not the job's.
  check_render_memory(plan);  // before the scene loads

  std::optional<tbb::global_control> thread_limit;
  if (options.threads > 0) thread_limit.emplace(tbb::global_control::max_allowed_parallelism, size_t(options.threads));
  const double resident_mb_before_scene = resident_mb_now();
  const auto loaded = load_planned_scene(plan);
  focus_planned_images(plan, *loaded);
  if (plan.settings.aovs.ids) plan.id_names = id_names_json(loaded->scene);
  check_render_memory(plan);  // with the scene and its BVH in use now
  const bool partial_files = plan.shard || options.checkpoint_s > 0 || options.resume;
  const std::optional<RunIdentity> identity = partial_files ? std::optional(make_run_identity(plan)) : std::nullopt;

  RunWriter writer(plan);
  int black_images = 0;
  const RunContext context{plan, *loaded, writer, identity ? &*identity : nullptr, &black_images, hooks, start};
  RunStats& run = result.stats;
  run.triangles = loaded->scene.stats.triangles;
  run.resident_mb_before_scene = resident_mb_before_scene;
  try {
    for (size_t i = 0; i < plan.images.size() && !context.stopped(); ++i)
      run.add(render_and_write(context, plan.images[i], i));
    if (!context.stopped()) {
      writer.write_contact_sheet();
      writer.write_id_names();
      run.wall_s = seconds_since(start);
      result.stats_json = make_stats_json(plan, run);
      if (!options.stats_path.empty()) writer.write_stats(result.stats_json);
    }
  } catch (...) {
    // Finished images stay, and the message says which (issue 25): hours of rendering are
    // not lost to a thumbnail sheet or a --stats file that could not be written.
    rethrow_listing_written(writer.written());
  }
  result.listed_files = writer.listed_files();
  // What was written stays: finished images and the interrupted one.
  result.stopped = context.stopped();
  if (result.stopped) return result;
  // Once per run, after it (the warning before the render covers scenes without any light).
  if (black_images == int(plan.images.size()) && scene_has_light(loaded->scene)) warn_camera_sees_no_light(*loaded);
  remove_checkpoints(plan);
  return result;
}

void run_render_command(const RenderOptions& options, Clock::time_point start) {
  const RenderRun run = run_render(options, start);
  if (const int signal_number = interrupt_signal()) throw Interrupted(signal_number);
  if (!options.quiet) print_summary_line(run.plan, run.stats, run.listed_files);
}

}  // namespace lr
