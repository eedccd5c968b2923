#include "app/image_writer.h"

#include <cmath>
#include <filesystem>

#include "app/json_text.h"
#include "app/option_values.h"
#include "app/ray_dump.h"
#include "core/error.h"

namespace lr {
namespace fs = std::filesystem;

// File and lens names are the user's bytes; in the metadata (shown by exrheader, oiiotool
// --info, image viewers) their control bytes are \xNN, as on the terminal (issue 25).
ImageMetadata make_image_metadata(const RenderPlan& plan, const PlannedImage& image) {
  const RenderOptions& o = plan.options;
  ImageMetadata md;
  md.strings = {{"lensrender:version", LR_VERSION},
                {"lensrender:scene", printable_inline(o.scene)},
                {"lensrender:lens_file", printable_inline(plan.lens_path)},
                {"lensrender:lens_name", printable_inline(plan.prescription.name)},
                {"lensrender:camera_model", o.camera_model},
                {"lensrender:lens_sampling", plan.realistic ? o.lens_sampling : "none"},
                {"lensrender:seed", std::to_string(o.seed)},
                {"lensrender:integrator", o.integrator},

                {"lensrender:dispersion", plan.realistic && plan.open_lens->is_dispersive() ? "on" : "off"},
                {"lensrender:film_distance_mm_exact", format_significant(image.film_mm, 17)}};
  md.floats = {{"lensrender:efl_mm", float(plan.open_paraxial.efl_mm)},
               {"lensrender:film_distance_mm", float(image.film_mm)},
               {"lensrender:stop_diameter_mm", float(image.stop_mm)},
               {"lensrender:f_number", float(image.f_number)},
               {"lensrender:focus_distance_m", float(image.focus_m)},
               {"lensrender:film_diagonal_mm", float(o.film_diagonal_mm)},
               {"lensrender:exposure_scale", float(plan.exposure_scale)}};
  md.ints = {{"lensrender:spp", o.spp}, {"lensrender:max_depth", o.max_depth}};
  if (plan.settings.aovs.any())
    md.strings.insert(md.strings.end(), {{"lensrender:aov", plan.settings.aovs.list()}, {"lensrender:aov_camera", o.aov_camera}});
  if (!plan.id_names.empty()) md.strings.emplace_back("lensrender:id_names", plan.id_names);
  if (plan.iris) {
    const IrisShape& iris = image.lens->iris_shape();
    md.ints.push_back({"lensrender:iris_blades", iris.blades});
    md.floats.push_back({"lensrender:iris_rotation_deg", float(iris.rotation_deg)});
    md.floats.push_back({"lensrender:iris_curvature", float(iris.curvature)});
    if (plan.aperture_mask) md.strings.push_back({"lensrender:aperture_mask", printable_inline(o.aperture_mask)});
  }
  return md;
}

void write_rendered_image(const std::string& path, const ImageRgb& pixels, const AovImage& aovs, float exposure_scale,
                          const ImageMetadata& md) {
  if (!aovs.channels.empty() && fs::path(path).extension() == ".exr")
    write_exr_with_channels(path, pixels, aovs.channels, aovs.pixels, md);
  else
    write_image(path, pixels, exposure_scale, md);
}

std::string id_names_json(const Scene& scene) {
  auto list = [](const std::vector<std::string>& names) {
    std::string out;
    for (const std::string& n : names) out += (out.empty() ? "" : ", ") + json_string(n);
    return "[" + out + "]";
  };
  std::vector<std::string> materials;
  for (const Material& m : scene.materials) materials.push_back(m.name);
  return "{\n  \"objects\": " + list(scene.object_names) + ",\n  \"materials\": " + list(materials) + "\n}\n";
}

void add_render_metadata(ImageMetadata& md, const RenderStats& stats, uint32_t spp_done_min, uint32_t spp_done_max,
                         bool interrupted) {
  md.floats.emplace_back("lensrender:render_time_s", float(stats.render_s));
  md.floats.emplace_back("lensrender:lens_survival", float(stats.lens_survival()));
  if (!interrupted) return;
  md.ints.emplace_back("lensrender:interrupted", 1);
  md.ints.emplace_back("lensrender:spp_done", int(spp_done_min));
  md.ints.emplace_back("lensrender:spp_done_max", int(spp_done_max));
}

std::vector<std::string> contact_sheet_label(const RenderPlan& plan, const PlannedImage& image) {
  std::vector<std::string> label = {
      "FILM " + format_significant(image.film_mm, 5) + " MM  STOP " + format_significant(image.stop_mm, 4) + " MM",
      "F/" + format_significant(image.f_number, 3) + "  FOCUS " + format_significant(image.focus_m, 4) + " M"};
  if (plan.iris) {
    const IrisShape& iris = image.lens->iris_shape();
    label.push_back(iris.blades == 0 ? std::string("CIRCULAR STOP")
                                     : std::to_string(iris.blades) + " BLADES  ROT " +
                                           format_significant(iris.rotation_deg, 4) + "  CURV " +
                                           format_significant(iris.curvature, 3));
  }
  return label;
}

void write_contact_sheet_file(const std::string& path, const std::vector<ImageRgb>& thumbnails,
                              const std::vector<std::vector<std::string>>& labels, int columns, float exposure_scale) {
  std::vector<ContactSheetEntry> entries;
  for (size_t i = 0; i < thumbnails.size(); ++i) entries.push_back({&thumbnails[i], labels[i]});
  ContactSheetLayout layout;
  layout.columns = columns;
  layout.max_thumbnail_width_px = kThumbnailWidthPx;
  write_image_srgb(path, make_contact_sheet(entries, exposure_scale, layout), 1.0f);
}

PartialRender describe_partial_render(const RenderPlan& plan, const PlannedImage& image, const RenderState& state,
                                      const RunIdentity& identity) {
  PartialRender p;
  p.identity = identity;
  if (plan.shard) {
    p.shard = plan.shard->index;
    p.shards = plan.shard->count;
  }
  p.image = image.index;
  p.images = plan.series_images;
  p.suffix = image.point.file_suffix;
  p.width = plan.width;
  p.height = plan.height;
  p.spp = plan.options.spp;
  p.aovs = plan.settings.aovs;
  p.range = state.range;
  p.tile_samples = state.tile_samples;
  p.stats = state.stats;
  p.label = contact_sheet_label(plan, image);
  p.sheet_columns = plan.sheet_columns;
  p.exposure_scale = plan.exposure_scale;
  p.image_metadata = make_image_metadata(plan, image);
  return p;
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

void RunWriter::write_image(const PlannedImage& image, const RenderState& state) {
  const ImageRgb pixels = state.film.develop();
  const AovImage aovs = state.film.develop_aovs();
  ImageMetadata md = make_image_metadata(m_plan, image);
  add_render_metadata(md, state.stats, state.min_tile_samples(), state.max_tile_samples(), !state.complete());
  for (const auto& path : image.outputs) {
    fs::create_directories(fs::absolute(path).parent_path());
    write_rendered_image(path, pixels, aovs, m_plan.exposure_scale, md);
    created(path, true);
  }
  if (!m_plan.sheet_path.empty()) {
    m_thumbnails.push_back(make_thumbnail(pixels, kThumbnailWidthPx));
    m_labels.push_back(contact_sheet_label(m_plan, image));
  }
}

void RunWriter::write_shard(const PlannedImage& image, const RenderState& state, const RunIdentity& identity) {
  fs::create_directories(fs::absolute(image.part_path).parent_path());
  write_partial_render(image.part_path, describe_partial_render(m_plan, image, state, identity), state.film.sums());
  created(image.part_path, true);
}

void RunWriter::write_contact_sheet() {
  if (m_plan.sheet_path.empty()) return;
  write_contact_sheet_file(m_plan.sheet_path, m_thumbnails, m_labels, m_plan.sheet_columns, m_plan.exposure_scale);
  created(m_plan.sheet_path, true);
}

void RunWriter::write_id_names() {
  if (m_plan.ids_path.empty()) return;
  fs::create_directories(fs::absolute(m_plan.ids_path).parent_path());
  write_text_atomically(m_plan.ids_path, m_plan.id_names);
  created(m_plan.ids_path, true);
}

void RunWriter::write_stats(const std::string& json) {
  const std::string& path = m_plan.options.stats_path;
  fs::create_directories(fs::absolute(path).parent_path());
  write_text_atomically(path, json);
  created(path, false);
}

}  // namespace lr
