#include "app/lens_drawing_commands.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "app/lens_tool_options.h"
#include "core/error.h"
#include "io/image_io.h"
#include "lens_files/coating_file.h"
#include "lens_files/lens_file.h"
#include "lens_tools/chromatic.h"
#include "lens_tools/ghosts.h"
#include "lens_tools/lens_bokeh.h"
#include "lens_tools/lens_diagram.h"
#include "lens_tools/lens_plots.h"
#include "lens_tools/svg.h"
#include "optics/lens_analysis.h"
#include "optics/lens_system.h"

namespace lr {
namespace {

namespace fs = std::filesystem;

struct DrawingLensOptions {
  LensToolOptions file;  // LENS, --lens-format, --aperture, --film
  double film_diag_mm = 43.27;  // the renderer's default: 36 x 24 mm full frame
  std::string output;
};

void add_common_options(CLI::App* cmd, DrawingLensOptions* o, const std::string& default_output) {
  o->output = default_output;
  add_lens_tool_options(cmd, &o->file);
  cmd->add_option("-o,--output", o->output, "output SVG file")->capture_default_str();
  cmd->add_option("--film", o->file.film_mm, "film distance (rear vertex to film), mm; default: a .zmx's image surface, else infinity focus");
  cmd->add_option("--film-diag", o->film_diag_mm, "film diagonal, mm")->capture_default_str();
}

// Validates the options and opens the lens with the film at --film or at infinity focus
// (ray fans need a real focus).
LensSystem open_lens(const DrawingLensOptions& o) {
  if (!(o.film_diag_mm > 0)) throw InputError::for_option("--film-diag", "the film diagonal must be a positive number of mm");
  if (fs::path(o.output).extension() != ".svg")
    throw InputError::for_option("--output", "the output must be an .svg file, found '" + o.output + "'");
  check_tool_output(o.file, o.output, "--output");
  return open_lens_for_tool(o.file, InfinityFocus::Required);
}

// What the ghost tools trace (issue 26): coatings as the lens file gives them, the rest from
// --coating; the sensor's reflectance; the field angle of the point at infinity.
struct GhostLensOptions {
  std::string coating = "none";
  double sensor_reflectance = 0;
  double field_deg = 0;
};

void add_ghost_lens_options(CLI::App* cmd, GhostLensOptions* o, const std::string& prefix) {
  cmd->add_option("--coating", o->coating,
                  prefix + "coating of the air-glass surfaces the lens file does not coat: none, single (MgF2 quarter "
                           "wave at 550 nm), multi (quarter-half-quarter) or a coating file (lenses/FORMAT.md)")
      ->capture_default_str();
  cmd->add_option("--sensor-reflectance", o->sensor_reflectance,
                  prefix + "reflectance of the film plane (0 to 1); above 0 it is a reflecting surface, index = the "
                           "surface count")
      ->capture_default_str();
}

void check_field_deg(double field_deg) {
  if (!(std::abs(field_deg) < 89))
    throw InputError::for_option("--field-deg", "the field angle must be between -89 and 89 degrees, found " +
                                                    format_number(field_deg, 3));
}

LensSystem with_ghost_reflections(LensSystem lens, const GhostLensOptions& o) {
  lens.set_reflections({.max_reflections = 2, .sensor_reflectance = o.sensor_reflectance,
                        .default_coating = coating_for_option(o.coating)});
  return lens;
}

// Surfaces a ghost can reflect at, for the option's error: index changes and, with a
// sensor reflectance, the film plane.
bool reflects_at(const LensSystem& lens, int surface) {
  const int n = int(lens.surfaces().size());
  if (surface == n) return lens.reflections().sensor_reflectance > 0;
  return surface >= 0 && surface < n && lens.surface_reflectance_at(surface, true, 1.0, 550) > 0;
}

std::string ghost_label(const TracedGhost& g) {
  return "ghost " + std::to_string(g.second) + " -> " + std::to_string(g.first) + ": " + format_number(100 * g.energy, 4) +
         "% of the direct image, RMS radius " + format_number(g.rms_radius_mm, 2) + " mm on the film";
}

struct DrawOptions {
  DrawingLensOptions lens;
  int rays = 0;  // 0: the view's default
  std::string view = "2d";
  std::vector<double> fields{0.0, 0.5, 1.0};
  bool chromatic = false;
  std::vector<int> ghost;  // {I, J}: the ghost path that reflects at J, then I
  GhostLensOptions ghost_lens;
};

// `lens draw --ghost I,J`: the ghost's meridional fan from a point at infinity at
// --field-deg, in place of the film fans.
void add_ghost_fan(const DrawOptions& o, const LensSystem& plain, LensDrawingOptions* options) {
  if (o.ghost.size() != 2 || !(o.ghost[0] < o.ghost[1]))
    throw InputError::for_option("--ghost", "give two surface indices I,J with I < J (light reflects at J, then at I)");
  if (o.view != "2d") throw InputError::for_option("--ghost", "draws in the 2d cross-section; use --view 2d");
  check_field_deg(o.ghost_lens.field_deg);
  const LensSystem lens = with_ghost_reflections(plain, o.ghost_lens);
  for (int k : o.ghost)
    if (!reflects_at(lens, k))
      throw InputError::for_option("--ghost", "surface " + std::to_string(k) + " of " + lens.prescription().name +
                                                  " does not reflect (it must be a surface between two media, 0 to " +
                                                  std::to_string(lens.surfaces().size() - 1) +
                                                  ", or the film plane " + std::to_string(lens.surfaces().size()) +
                                                  " with --sensor-reflectance)");
  const int rays = o.rays > 0 ? o.rays : 11;
  LensDrawingOptions::GhostFan fan;
  fan.rays = trace_ghost_fan(lens, o.ghost[0], o.ghost[1], o.ghost_lens.field_deg, rays, 0.5 * o.lens.film_diag_mm);
  if (fan.rays.empty())
    throw InputError::for_option("--ghost", "no ray of a point at infinity at " + format_number(o.ghost_lens.field_deg, 2) +
                                                " deg reaches the film (--film-diag) along the ghost " + std::to_string(o.ghost[1]) +
                                                " -> " + std::to_string(o.ghost[0]));
  fan.label = "ghost path: reflected at surface " + std::to_string(o.ghost[1]) + ", then " + std::to_string(o.ghost[0]) +
              " (point at infinity, " + format_number(o.ghost_lens.field_deg, 2) + " deg)";
  options->ghost_fans.push_back(std::move(fan));
  options->field_fractions.clear();
}

void run_draw(const DrawOptions& o) {
  if (o.rays < 0 || o.rays > 10000) throw InputError::for_option("--rays", "give between 1 and 10000 rays");
  if (o.fields.empty()) throw InputError::for_option("--field", "give at least one film height");
  for (double f : o.fields)
    if (!(f >= 0 && f <= 1.5))
      throw InputError::for_option("--field", "film heights are fractions of the half-diagonal, 0 to 1.5");
  const LensSystem lens = open_lens(o.lens);
  LensDrawingOptions options;
  options.film_diagonal_mm = o.lens.film_diag_mm;
  options.field_fractions = o.fields;
  if (o.rays > 0) options.rays_per_fan = options.rays_per_field_3d = o.rays;
  if (o.chromatic) {
    if (o.view != "2d") throw InputError::for_option("--chromatic", "draws the 2d cross-section's fans; use --view 2d");
    if (!lens.is_dispersive())
      throw InputError::for_option("--chromatic", lens.prescription().name +
                                                      " has no dispersion data (no Abbe numbers or glass names)");
    options.wavelengths_nm = {kWavelengthF_nm, kWavelengthD_nm, kWavelengthC_nm};
  }
  if (!o.ghost.empty()) {
    if (o.chromatic) throw InputError::for_option("--ghost", "draws one ghost path at 550 nm; leave out --chromatic");
    add_ghost_fan(o, lens, &options);
  }
  const std::string svg = o.view == "3d" ? draw_lens_hits_3d_svg(lens, options) : draw_lens_cross_section_svg(lens, options);
  write_tool_output(o.lens.output, svg, "--output");
  std::printf("lensrender: wrote %s (%s view of %s, film %.3f mm, stop %.3f mm)\n",
              printable_inline(o.lens.output).c_str(), o.view.c_str(),
              printable_inline(lens.prescription().name).c_str(), lens.film_distance_mm(), lens.stop_diameter_mm());
}

struct PlotOptions {
  DrawingLensOptions lens;
  std::string what;
  double point_m = 2.0;  // bokeh: the point source's distance from the film
  GhostLensOptions ghost_lens;  // ghosts
  int ghost_rays = 300;         // ghosts: rays across the beam, per ghost and wavelength
  int ghost_width_px = 240;     // ghosts: the picture's width
};

// The picture's grey levels: log10 of the value over 4 decades below the brightest pixel
// (ghosts span orders of magnitude), written as PNG code values (sRGB-decoded here, since
// write_image_srgb encodes).
constexpr double kGhostDecades = 4;
ImageRgb ghost_picture(const GhostImage& g) {
  double peak = 0;
  for (const auto& channel : g.channels) peak = std::max(peak, *std::max_element(channel.begin(), channel.end()));
  ImageRgb image(g.width_px, g.height_px);
  for (int row = 0; row < g.height_px; ++row)
    for (int col = 0; col < g.width_px; ++col) {
      float rgb[3] = {0, 0, 0};
      for (size_t c = 0; c < std::min<size_t>(3, g.channels.size()); ++c) {
        const double v = g.channels[c][size_t(row) * size_t(g.width_px) + size_t(col)];
        const double level = peak > 0 && v > 0 ? std::clamp(1 + std::log10(v / peak) / kGhostDecades, 0.0, 1.0) : 0.0;
        rgb[c] = srgb_to_linear(float(level));
      }
      if (g.channels.size() == 1) rgb[1] = rgb[2] = rgb[0];
      image.at(col, row) = {rgb[0], rgb[1], rgb[2]};
    }
  return image;
}

std::string ghost_csv(const GhostImage& image, const std::vector<GhostPrediction>& predicted) {
  std::string csv = "first,second,relative_energy,centroid_x_mm,centroid_y_mm,rms_radius_mm,rays,"
                    "paraxial_radius_mm,paraxial_relative_energy\n";
  char line[256];
  for (const TracedGhost& g : image.ghosts) {
    double radius = NAN, energy = NAN;
    for (const GhostPrediction& p : predicted)
      if (p.first == g.first && p.second == g.second) radius = p.film_radius_mm, energy = p.relative_energy;
    std::snprintf(line, sizeof line, "%d,%d,%.9g,%.9g,%.9g,%.9g,%lld,%.9g,%.9g\n", g.first, g.second, g.energy,
                  g.centroid_mm.x, g.centroid_mm.y, g.rms_radius_mm, g.rays, radius, energy);
    csv += line;
  }
  return csv;
}

// `--what ghosts` (issue 26): the film image of a point light at infinity at --field-deg,
// ghosts only, as a PNG (and its values as a linear EXR), the ghosts' numbers as CSV, and
// the SVG cross-section with the paths of the three brightest.
constexpr int kDrawnGhosts = 3;
void run_ghost_plot(const PlotOptions& o, const LensSystem& plain) {
  check_field_deg(o.ghost_lens.field_deg);
  if (o.ghost_rays < 1 || o.ghost_rays > 4000)
    throw InputError::for_option("--rays", "give between 1 and 4000 rays across the beam");
  if (o.ghost_width_px < 2 || o.ghost_width_px > 2000)
    throw InputError::for_option("--width", "give a picture width between 2 and 2000 pixels");
  const fs::path svg_path(o.lens.output);
  const std::string png_path = fs::path(svg_path).replace_extension(".png").string();
  const std::string exr_path = fs::path(svg_path).replace_extension(".exr").string();
  const std::string csv_path = fs::path(svg_path).replace_extension(".csv").string();
  for (const std::string& path : {png_path, exr_path, csv_path}) check_tool_output(o.lens.file, path, "--output");
  const LensSystem lens = with_ghost_reflections(plain, o.ghost_lens);
  GhostImageOptions options;
  options.field_deg = o.ghost_lens.field_deg;
  options.film_diagonal_mm = o.lens.film_diag_mm;
  options.rays_per_side = o.ghost_rays;
  options.width_px = o.ghost_width_px;
  const GhostImage image = render_ghost_image(lens, options);
  if (image.ghosts.empty())
    throw InputError::for_option("--what", "no ghost of a point at infinity at " + format_number(options.field_deg, 2) +
                                               " deg reaches the film through " + lens.prescription().name);
  LensDrawingOptions drawing;
  drawing.film_diagonal_mm = o.lens.film_diag_mm;
  drawing.field_fractions.clear();
  for (size_t k = 0; k < image.ghosts.size() && int(drawing.ghost_fans.size()) < kDrawnGhosts; ++k) {
    const TracedGhost& g = image.ghosts[k];
    LensDrawingOptions::GhostFan fan{ghost_label(g), trace_ghost_fan(lens, g.first, g.second, options.field_deg, 7,
                                                                     0.5 * o.lens.film_diag_mm)};
    if (!fan.rays.empty()) drawing.ghost_fans.push_back(std::move(fan));
  }
  const ImageRgb linear = [&] {
    ImageRgb l(image.width_px, image.height_px);
    for (size_t i = 0; i < l.pixels.size(); ++i)
      l.pixels[i] = {float(image.channels[0][i]), float(image.channels[std::min<size_t>(1, image.channels.size() - 1)][i]),
                     float(image.channels[std::min<size_t>(2, image.channels.size() - 1)][i])};
    return l;
  }();
  write_image_srgb(png_path, ghost_picture(image), 1.0f);
  write_image_linear(exr_path, linear);
  write_tool_output(csv_path, ghost_csv(image, predict_ghosts(lens)), "--output");
  write_tool_output(o.lens.output, draw_lens_cross_section_svg(lens, drawing), "--output");
  const TracedGhost& top = image.ghosts.front();
  std::printf("lensrender: wrote %s, %s, %s and %s (%zu ghosts at %.2f deg; brightest %d -> %d: %.4g%% of the direct "
              "image; PNG: log scale, %g decades below its brightest pixel, R G B = 610 550 465 nm)\n",
              printable_inline(o.lens.output).c_str(), printable_inline(png_path).c_str(),
              printable_inline(exr_path).c_str(), printable_inline(csv_path).c_str(), image.ghosts.size(),
              options.field_deg, top.second, top.first, 100 * top.energy, kGhostDecades);
}

// `--what bokeh` (issue 11): the point-spread panels as a PNG beside the SVG that shows it,
// and their values as CSV. One grey scale for all panels (their brightness compares).
void run_bokeh_plot(const PlotOptions& o, const LensSystem& lens) {
  const fs::path svg_path(o.lens.output);
  const std::string png_path = fs::path(svg_path).replace_extension(".png").string();
  const std::string csv_path = fs::path(svg_path).replace_extension(".csv").string();
  check_tool_output(o.lens.file, png_path, "--output");
  check_tool_output(o.lens.file, csv_path, "--output");
  check_tool_film_clears_rear(o.lens.file, lens);
  const std::vector<PointSpread> panels = compute_bokeh_panels(lens, o.lens.film_diag_mm, o.point_m);
  const int size = panels.front().size_px, gap = 8;
  ImageRgb image(int(panels.size()) * size + (int(panels.size()) - 1) * gap, size);
  double peak = 0;
  for (const PointSpread& p : panels) peak = std::max(peak, *std::max_element(p.values.begin(), p.values.end()));
  for (size_t i = 0; i < panels.size(); ++i)
    for (int row = 0; row < size; ++row)
      for (int col = 0; col < size; ++col) {
        const float v = float(panels[i].values[size_t(row) * size_t(size) + size_t(col)] / peak);
        image.at(int(i) * (size + gap) + col, row) = {v, v, v};
      }
  for (size_t i = 1; i < panels.size(); ++i)
    for (int row = 0; row < size; ++row)
      for (int col = 0; col < gap; ++col) image.at(int(i) * (size + gap) - gap + col, row) = {1, 1, 1};
  write_image_srgb(png_path, image, 1.0f);
  write_tool_output(csv_path, render_bokeh_csv(panels), "--output");
  write_tool_output(o.lens.output, render_bokeh_svg(lens, panels, fs::path(png_path).filename().string()), "--output");
  std::printf("lensrender: wrote %s, %s and %s (%zu panels, %.4f mm pixels)\n", printable_inline(o.lens.output).c_str(),
              printable_inline(png_path).c_str(), printable_inline(csv_path).c_str(), panels.size(),
              panels.front().pixel_mm);
}

void run_plot(const PlotOptions& o) {
  const LensSystem lens = open_lens(o.lens);
  if (o.what == "bokeh") return run_bokeh_plot(o, lens);
  if (o.what == "ghosts") return run_ghost_plot(o, lens);
  const std::string csv_path = fs::path(o.lens.output).replace_extension(".csv").string();
  check_tool_output(o.lens.file, csv_path, "--output");
  Chart chart;
  if (o.what == "vignetting")
    chart = make_vignetting_chart(lens, o.lens.film_diag_mm);
  else if (o.what == "distortion")
    chart = make_distortion_chart(lens, o.lens.film_diag_mm);
  else if (o.what == "chromatic")
    chart = make_chromatic_chart(lens);
  else
    chart = make_focus_chart(lens);
  if (chart.csv_rows.empty())
    throw InputError::for_option("--what", "nothing to plot: no " + o.what + " data for this lens at these settings");
  write_tool_output(o.lens.output, render_chart_svg(chart), "--output");
  write_tool_output(csv_path, render_chart_csv(chart), "--output");
  std::printf("lensrender: wrote %s and %s (%zu points)\n", printable_inline(o.lens.output).c_str(),
              printable_inline(csv_path).c_str(), chart.csv_rows.size());
}

}  // namespace

void add_lens_drawing_commands(CLI::App& lens_subcommand) {
  auto draw = std::make_shared<DrawOptions>();
  CLI::App* draw_cmd = lens_subcommand.add_subcommand(
      "draw", "SVG of the lens to scale with ray fans from the film (2d), or of where rays hit each surface (3d)");
  add_common_options(draw_cmd, &draw->lens, "lens.svg");
  draw_cmd->add_option("--rays", draw->rays, "rays per fan (2d, default 11) or per film point (3d, default 144)");
  draw_cmd->add_option("--view", draw->view, "2d: cross-section with ray fans; 3d: oblique view of surface hits")
      ->check(CLI::IsMember({"2d", "3d"}))
      ->capture_default_str();
  draw_cmd->add_option("--field", draw->fields, "film heights of the fans, fractions of the half-diagonal")
      ->delimiter(',')
      ->capture_default_str();
  draw_cmd->add_flag("--chromatic", draw->chromatic,
                     "trace every fan at the F, d and C lines (486.1, 587.6, 656.3 nm) and draw it in that colour");
  draw_cmd->add_option("--ghost", draw->ghost,
                       "I,J: draw the ghost path that reflects at surface J, then at surface I (file order, I < J; "
                       "J = the surface count: the film plane), from a point at infinity at --field-deg, in place of "
                       "the film fans (--rays of them, default 11)")
      ->delimiter(',')
      ->expected(2);
  draw_cmd->add_option("--field-deg", draw->ghost_lens.field_deg,
                       "--ghost: field angle of the point at infinity, degrees (in the drawing's plane)")
      ->capture_default_str();
  add_ghost_lens_options(draw_cmd, &draw->ghost_lens, "--ghost: ");
  draw_cmd->callback([draw] { run_draw(*draw); });

  auto plot = std::make_shared<PlotOptions>();
  CLI::App* plot_cmd = lens_subcommand.add_subcommand(
      "plot", "SVG chart + CSV: relative illumination, chief-ray distortion, focus distance against film distance, "
      "chromatic focal shift; the point-spread function (bokeh) or the ghosts of a point light (SVG + PNG + CSV)");
  add_common_options(plot_cmd, &plot->lens, "chart.svg");
  plot_cmd->add_option("--what", plot->what,
                       "vignetting, distortion, focus, chromatic (focus shift against wavelength, 400-700 nm; "
                       "lenses with dispersion data), bokeh (the point-spread function of a defocused point at "
                       "the centre and the corner: SVG + PNG + CSV), or ghosts (the film image of a point light at "
                       "infinity at --field-deg, ghosts only: PNG + EXR + CSV, and the SVG cross-section with the "
                       "paths of the three brightest)")
      ->required()
      ->check(CLI::IsMember({"vignetting", "distortion", "focus", "chromatic", "bokeh", "ghosts"}));
  plot_cmd->add_option("--point", plot->point_m, "bokeh: distance of the point source from the film, m")
      ->capture_default_str();
  plot_cmd->add_option("--field-deg", plot->ghost_lens.field_deg,
                       "ghosts: field angle of the point light at infinity, degrees (its direct image toward film -x: right of the "
                       "picture's centre)")
      ->capture_default_str();
  plot_cmd->add_option("--rays", plot->ghost_rays,
                       "ghosts: rays across the beam's diameter, per ghost and wavelength (about 0.8 N^2 rays each)")
      ->capture_default_str();
  plot_cmd->add_option("--width", plot->ghost_width_px,
                       "ghosts: width of the picture in pixels (its height 2/3 of it; it shows the 3:2 film of "
                       "--film-diag)")
      ->capture_default_str();
  add_ghost_lens_options(plot_cmd, &plot->ghost_lens, "ghosts: ");
  plot_cmd->callback([plot] { run_plot(*plot); });
}

}  // namespace lr
