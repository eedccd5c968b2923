#include "app/image_writer.h"

#include <cmath>
#include <filesystem>

#include "app/option_values.h"
#include "app/ray_dump.h"

namespace lr {
namespace fs = std::filesystem;

ImageMetadata make_image_metadata(const RenderPlan& plan, const PlannedImage& image, const RenderStats& stats) {
  const RenderOptions& o = plan.options;
  ImageMetadata md;
  md.strings = {{"lensrender:version", LR_VERSION},
                {"lensrender:scene", o.scene},
                {"lensrender:lens_file", plan.lens_path},
                {"lensrender:lens_name", plan.prescription.name},
                {"lensrender:camera_model", o.camera_model},
                {"lensrender:lens_sampling", plan.realistic ? o.lens_sampling : "none"},
                {"lensrender:seed", std::to_string(o.seed)},
                {"lensrender:dispersion", plan.realistic && plan.open_lens->is_dispersive() ? "on" : "off"},
                {"lensrender:film_distance_mm_exact", format_significant(image.film_mm, 17)}};
  md.floats = {{"lensrender:efl_mm", float(plan.open_paraxial.efl_mm)},
               {"lensrender:film_distance_mm", float(image.film_mm)},
               {"lensrender:stop_diameter_mm", float(image.stop_mm)},
               {"lensrender:f_number", float(image.f_number)},
               {"lensrender:focus_distance_m", float(image.focus_m)},
               {"lensrender:film_diagonal_mm", float(o.film_diagonal_mm)},
               {"lensrender:exposure_scale", float(plan.exposure_scale)},
               {"lensrender:render_time_s", float(stats.render_s)},
               {"lensrender:lens_survival", float(stats.lens_survival())}};
  md.ints = {{"lensrender:spp", o.spp}, {"lensrender:max_depth", o.max_depth}};
  return md;
}

std::vector<std::string> contact_sheet_label(const PlannedImage& image) {
  return {"FILM " + format_significant(image.film_mm, 5) + " MM  STOP " + format_significant(image.stop_mm, 4) + " MM",
          "F/" + format_significant(image.f_number, 3) + "  FOCUS " + format_significant(image.focus_m, 4) + " M"};
}

void RunWriter::created(const std::string& path, bool listed) {
  m_written.add(path);
  if (listed) m_listed.push_back(path);
}

void RunWriter::write_ray_dump(const PlannedImage& image) {
  const RenderOptions& o = m_plan.options;
  if (o.dump_rays.empty()) return;
  const FilmGeometry film = m_plan.film();
  lr::write_ray_dump(o.dump_rays, *image.lens, film.width_mm(), film.height_mm(), o.dump_rays_points, o.dump_rays_per_point,
                 o.seed);
  created(o.dump_rays, true);
}

void RunWriter::write_image(const PlannedImage& image, const ImageRgb& pixels, const RenderStats& stats) {
  const ImageMetadata md = make_image_metadata(m_plan, image, stats);
  for (const auto& path : image.outputs) {
    fs::create_directories(fs::absolute(path).parent_path());
    lr::write_image(path, pixels, m_plan.exposure_scale, md);
    created(path, true);
  }
  if (!m_plan.sheet_path.empty()) m_thumbnails.push_back(make_thumbnail(pixels, m_layout.max_thumbnail_width_px));
}

void RunWriter::write_contact_sheet() {
  if (m_plan.sheet_path.empty()) return;
  std::vector<ContactSheetEntry> entries;
  for (size_t i = 0; i < m_thumbnails.size(); ++i) entries.push_back({&m_thumbnails[i], contact_sheet_label(m_plan.images[i])});
  // Rows follow the outer sweep axis when there are two.
  const auto& axes = m_plan.axes;
  m_layout.columns = axes.size() == 2 && axes[1].swept() && axes[0].swept()
                         ? int(axes[1].values.size())
                         : int(std::ceil(std::sqrt(double(m_thumbnails.size()))));
  const ImageRgb sheet = make_contact_sheet(entries, m_plan.exposure_scale, m_layout);
  write_image_srgb(m_plan.sheet_path, sheet, 1.0f);
  created(m_plan.sheet_path, true);
}

void RunWriter::write_stats(const std::string& json) {
  const std::string& path = m_plan.options.stats_path;
  fs::create_directories(fs::absolute(path).parent_path());
  write_text_atomically(path, json);
  created(path, false);
}

}  // namespace lr
