// The render command's write step: each image's files with metadata, the --dump-rays CSV,
// the contact sheet of a series and the --stats document. Every file written is removed
// again unless the run commits, so a run that fails leaves nothing behind.
#pragma once
#include <string>
#include <vector>

#include "app/contact_sheet.h"
#include "app/output_files.h"
#include "app/render_plan.h"
#include "core/image.h"
#include "io/image_io.h"
#include "render/renderer.h"

namespace lr {

// The run's settings, this image's lens and its statistics, as EXR/PNG attributes.
ImageMetadata make_image_metadata(const RenderPlan& plan, const PlannedImage& image, const RenderStats& stats);
// The two lines under an image's thumbnail on the contact sheet.
std::vector<std::string> contact_sheet_label(const PlannedImage& image);

class RunWriter {
 public:
  explicit RunWriter(const RenderPlan& plan) : m_plan(plan) {}
  void write_ray_dump(const PlannedImage& image);
  // Writes every output of `image` and keeps its thumbnail for the contact sheet.
  void write_image(const PlannedImage& image, const ImageRgb& pixels, const RenderStats& stats);
  // Writes the contact sheet when the plan has one (after every write_image).
  void write_contact_sheet();
  void write_stats(const std::string& json);
  // The run succeeded: keep the files.
  void commit() { m_written.commit(); }
  // Files for the summary line (images, ray dump, contact sheet).
  const std::vector<std::string>& listed_files() const { return m_listed; }

 private:
  void created(const std::string& path, bool listed);
  const RenderPlan& m_plan;
  WrittenFiles m_written;
  std::vector<std::string> m_listed;
  std::vector<ImageRgb> m_thumbnails;
  ContactSheetLayout m_layout;
};

}  // namespace lr
