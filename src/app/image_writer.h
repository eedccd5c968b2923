// The render command's write step: each image's files with metadata (or its shard), the
// --dump-rays CSV, the contact sheet of a series and the --stats document. Each file is
// renamed into place complete and stays when a later one fails (output_files.h
// WrittenFiles); the run's failure lists them. Checkpoints are not among them: they are kept
// for --resume until their image is done.
#pragma once
#include <string>
#include <vector>

#include "app/contact_sheet.h"
#include "app/output_files.h"
#include "app/partial_render_file.h"
#include "app/render_plan.h"
#include "app/run_identity.h"
#include "core/image.h"
#include "io/image_io.h"
#include "render/renderer.h"
#include "scene/scene.h"

namespace lr {

// The run's settings and this image's lens, as EXR/PNG attributes (what a shard carries for
// the final image).
ImageMetadata make_image_metadata(const RenderPlan& plan, const PlannedImage& image);
// Writes `pixels` (and the AOVs, into an EXR) to `path` by its extension.
void write_rendered_image(const std::string& path, const ImageRgb& pixels, const AovImage& aovs, float exposure_scale,
                          const ImageMetadata& md);
// The JSON document of plan.ids_path: {"objects": [names by objectId], "materials": [names by materialId]}.
std::string id_names_json(const Scene& scene);
// Adds the figures of the samples rendered (render time, lens survival) and, for a render
// that stopped early, lensrender:interrupted = 1 and the samples per pixel done (the least
// and the most over the tiles: they differ by at most one pass).
void add_render_metadata(ImageMetadata& md, const RenderStats& stats, uint32_t spp_done_min, uint32_t spp_done_max,
                         bool interrupted);
// The lines under an image's thumbnail on the contact sheet (a third with the iris).
std::vector<std::string> contact_sheet_label(const RenderPlan& plan, const PlannedImage& image);
// The thumbnails (of equal size) with their labels, `columns` wide, as an sRGB PNG.
void write_contact_sheet_file(const std::string& path, const std::vector<ImageRgb>& thumbnails,
                              const std::vector<std::vector<std::string>>& labels, int columns, float exposure_scale);
inline constexpr int kThumbnailWidthPx = 256;

// The partial render file of `image`: its sums, progress and counters, the run's identity.
PartialRender describe_partial_render(const RenderPlan& plan, const PlannedImage& image, const RenderState& state,
                                      const RunIdentity& identity);

class RunWriter {
 public:
  explicit RunWriter(const RenderPlan& plan) : m_plan(plan) {}
  void write_ray_dump(const PlannedImage& image);
  // Writes every output of `image` (the state developed; interrupted when incomplete) and
  // keeps its thumbnail for the contact sheet.
  void write_image(const PlannedImage& image, const RenderState& state);
  // Writes the shard of `image` (a run output).
  void write_shard(const PlannedImage& image, const RenderState& state, const RunIdentity& identity);
  // Writes the contact sheet when the plan has one (after every write_image).
  void write_contact_sheet();
  void write_stats(const std::string& json);
  // --aov id: the names of the objectId and materialId values (plan.id_names into
  // plan.ids_path), once per run.
  void write_id_names();
  // Every file written so far (for a failure's message).
  const WrittenFiles& written() const { return m_written; }
  // Files for the summary line (images, shards, ray dump, contact sheet).
  const std::vector<std::string>& listed_files() const { return m_listed; }

 private:
  void created(const std::string& path, bool listed);
  const RenderPlan& m_plan;
  WrittenFiles m_written;
  std::vector<std::string> m_listed;
  std::vector<ImageRgb> m_thumbnails;
  std::vector<std::vector<std::string>> m_labels;
};

}  // namespace lr
