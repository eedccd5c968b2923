// The render command's plan (plan -> load -> render -> accumulate -> write): every option
// parsed and validated, the lens loaded, and the images of the run — one, or one per point
// of a series — each with its lens settings and output files, all before the scene loads.
//
// Where things go:
//  - a new render option: a field in RenderOptions (options.h), its CLI line in options.cpp,
//    its validation and translation into RenderSettings in make_render_plan (render_plan.cpp);
//  - a new series axis (an option that takes a list or start:stop:count): one row in
//    kSeriesOptions (render_plan.cpp) and where its value takes effect in configure_image
//    (same file); its file-name tag, the contact sheet and the EXR metadata follow from the row
//    (metadata and labels: image_writer.cpp).
#pragma once
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "app/options.h"
#include "app/output_files.h"
#include "app/sweep.h"
#include "camera/camera.h"
#include "core/vec.h"
#include "lens_files/lens_file.h"
#include "optics/lens_analysis.h"
#include "optics/lens_system.h"
#include "render/renderer.h"

namespace lr {

// One image of the run.
struct PlannedImage {
  int index = 0;  // in the series (0-based), also when --image renders it alone
  SweepPoint point;
  // This image's lens: stop and film distance set (with --focus-on the film distance is
  // final only after focus_planned_images, which needs the scene).
  std::shared_ptr<LensSystem> lens;
  std::vector<std::string> outputs;  // BASE_suffix.exr/.png, or the one file named; none for a shard
  SampleRange range;                 // the samples this run renders: [0, spp), or the shard's
  // The partial render file: the shard (--shard), else the checkpoint (--checkpoint,
  // --resume); empty when neither.
  std::string part_path;
  // Derived from the final lens (set by focus_planned_images).
  double film_mm = 0;
  double stop_mm = 0;
  double f_number = 0;
  double focus_m = 0;  // where the real lens focuses at film_mm, from the film plane
};

// --env: a constant radiance, an image path, or neither (the scene's own environment).
struct EnvironmentChoice {
  std::optional<Rgb> constant;
  std::string path;
};

// --shard K/N.
struct ShardChoice {
  int index = 1, count = 1;  // K, N
};

struct RenderPlan {
  RenderOptions options;  // as given
  int width = 0, height = 0;
  std::vector<SweepAxis> axes;  // the series options given, in kSeriesOptions order
  std::vector<PlannedImage> images;  // the images this run renders (one with --image)
  int series_images = 1;             // images in the whole series
  int sheet_columns = 1;             // contact-sheet columns for the whole series
  std::optional<ShardChoice> shard;
  std::optional<Vec2d> focus_pixel;  // --focus-on
  bool iris = false;  // --blades, --blade-rotation, --blade-curvature or --aperture-mask given
  std::shared_ptr<const TransmissionMask> aperture_mask;  // --aperture-mask; null without
  EnvironmentChoice environment;

  std::string lens_path;
  LensPrescription prescription;
  std::shared_ptr<const LensSystem> open_lens;  // fully open, at its back focal distance
  ParaxialProperties open_paraxial;

  std::string output;      // -o, or out/<scene stem>
  std::string sheet_path;  // the contact sheet; empty when none is written
  std::string ids_path;    // --aov id: BASE.ids.json, the names of the ids; empty when none is written
  std::string id_names;    // --aov id: its JSON (id_names_json), set when the scene loads; also in the EXR metadata
  std::vector<OutputEntry> outputs;  // every file the run writes
  std::vector<std::string> inputs;   // every file it reads (the scene's own added when it loads)
  // The files the scene loader read besides the scene (Scene::files_read; set with the scene,
  // or by find_scene_files): part of the run identity.
  std::vector<std::string> scene_files;

  bool realistic = true;  // --camera-model realistic
  LensSampling sampling = LensSampling::ExitPupil;
  // One exposure for the whole run (PNG and contact sheet), from the lens fully open.
  float exposure_scale = 1;
  RenderSettings settings;

  bool series() const { return series_images > 1; }
  FilmGeometry film() const;
};

// The partial render file names: BASE_suffix.shard-K-of-N.exr and BASE_suffix.checkpoint.exr.
std::string shard_path(const std::string& output, const std::string& suffix, int shard, int shards);
std::string checkpoint_path(const std::string& output, const std::string& suffix);

// Whether the run writes its images (EXR/PNG, a series' contact sheet, the --aov id names):
// the CLI does; the Python module returns them as arrays and writes them only with output=.
// Either way the other outputs the options name (--stats, --dump-rays, shards, checkpoints)
// are written.
enum class ImageFiles { Written, NotWritten };

// Validates everything that needs no scene (options, lens file, output paths against the
// inputs, every image's lens settings). Throws InputError naming the option or file.
RenderPlan make_render_plan(const RenderOptions& options, ImageFiles image_files = ImageFiles::Written);

}  // namespace lr
