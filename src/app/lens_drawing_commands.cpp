#include "app/lens_drawing_commands.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "app/lens_tool_options.h"
#include "core/error.h"
#include "io/image_io.h"
#include "lens_files/lens_file.h"
#include "lens_tools/chromatic.h"
#include "lens_tools/lens_bokeh.h"
#include "lens_tools/lens_diagram.h"
#include "lens_tools/lens_plots.h"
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

struct DrawOptions {
  DrawingLensOptions lens;
  int rays = 0;  // 0: the view's default
  std::string view = "2d";
  std::vector<double> fields{0.0, 0.5, 1.0};
  bool chromatic = false;
};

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
};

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
  draw_cmd->callback([draw] { run_draw(*draw); });

  auto plot = std::make_shared<PlotOptions>();
  CLI::App* plot_cmd = lens_subcommand.add_subcommand(
      "plot", "SVG chart + CSV: relative illumination, chief-ray distortion, focus distance against film distance, or "
      "chromatic focal shift");
  add_common_options(plot_cmd, &plot->lens, "chart.svg");
  plot_cmd->add_option("--what", plot->what,
                       "vignetting, distortion, focus, chromatic (focus shift against wavelength, 400-700 nm; "
                       "lenses with dispersion data), or bokeh (the point-spread function of a defocused point at "
                       "the centre and the corner: SVG + PNG + CSV)")
      ->required()
      ->check(CLI::IsMember({"vignetting", "distortion", "focus", "chromatic", "bokeh"}));
  plot_cmd->add_option("--point", plot->point_m, "bokeh: distance of the point source from the film, m")
      ->capture_default_str();
  plot_cmd->callback([plot] { run_plot(*plot); });
}

}  // namespace lr
