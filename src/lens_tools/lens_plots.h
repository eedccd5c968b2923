// Charts of a lens's imaging (issue 5, `lensrender lens plot`): relative illumination
// (vignetting), chief-ray distortion, and focused distance against film distance; each as
// an SVG line chart and the same numbers as CSV.
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "optics/lens_system.h"

namespace lr {

struct ChartSeries {
  std::string label;
  std::vector<double> x, y;
  bool dashed = false;
};

struct Chart {
  std::string title;
  std::string x_label;  // with the unit, e.g. "film position from the centre (mm)"
  std::string y_label;
  bool log_y = false;   // decade axis (all y must be > 0)
  std::vector<ChartSeries> series;
  std::vector<std::string> csv_header;
  std::vector<std::vector<double>> csv_rows;
};

// Line chart with axes, ticks, tick labels, axis labels, title and legend (well-formed SVG).
std::string render_chart_svg(const Chart& chart);
// Header line, then one row per csv_rows entry (%.9g, comma separated).
std::string render_chart_csv(const Chart& chart);

// Relative illumination at film points (0, r, 0), r from 0 to max_film_radius_mm in
// `positions` steps: rays to rays_per_axis^2 equal-area points (a golden-angle spiral) on the
// rear-vertex plane (a disk of rear_aim_radius_mm), each passing ray weighted by Kolb
// et al.'s A cos^4(theta) / d^2 (eq. 4 with the sample area on the plane at distance d),
// so the value is the film irradiance under a uniform scene of unit radiance; `relative`
// is it divided by its value at r = 0.
struct RelativeIllumination {
  std::vector<double> film_radius_mm;
  std::vector<double> irradiance;     // W/m^2 per unit radiance, i.e. projected solid angle (sr)
  std::vector<double> relative;       // irradiance / irradiance at the centre
  std::vector<double> pass_fraction;  // passing rays / rays traced
};
RelativeIllumination compute_relative_illumination(const LensSystem& lens, double max_film_radius_mm, int positions,
                                                   int rays_per_axis);

// Chief rays of objects at infinity: for each field angle, the ray through the centre of the
// stop, found by bisection on its angle at the stop (the front group, traced from the stop
// centre toward the scene, maps that angle monotonically to the object angle); its height on
// the paraxial focal plane (film at the BFD) against the paraxial height EFL tan(angle).
// Field angles run from 0 to where the chief ray stops getting through or reaches
// max_film_radius_mm.
struct ChiefRayDistortion {
  std::vector<double> field_angle_deg;
  std::vector<double> paraxial_height_mm;
  std::vector<double> real_height_mm;
  std::vector<double> distortion_percent;  // 100 (real - paraxial) / paraxial (0 on axis)
};
// The chief ray of an object at infinity at field_angle_rad (in the meridional y-z plane,
// object above the axis): a ray toward the lens (direction with z < 0), starting 1 mm in
// front of the front vertex, that crosses the stop plane at the stop centre. Empty when no
// such ray gets through the lens's clear apertures.
std::optional<LensRay> find_chief_ray(const LensSystem& lens, double field_angle_rad);
ChiefRayDistortion compute_chief_ray_distortion(const LensSystem& lens, double max_film_radius_mm, int count);

// Each chart also fills csv_header/csv_rows. `film_diagonal_mm` sets the field plotted.
Chart make_vignetting_chart(const LensSystem& lens, double film_diagonal_mm);
Chart make_distortion_chart(const LensSystem& lens, double film_diagonal_mm);
// Focused object distance (m, from the film plane, lens_analysis.h focus_distance_for_film)
// for film distances from near infinity focus to a close focus of 10 EFL (or the closest the
// lens reaches), with the paraxial thick-lens (Gauss) curve from the principal planes.
Chart make_focus_chart(const LensSystem& lens);

}  // namespace lr
