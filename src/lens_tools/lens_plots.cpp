#include "lens_tools/lens_plots.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>

#include "core/error.h"
#include "lens_tools/lens_diagram.h"
#include "lens_tools/svg.h"
#include "optics/lens_analysis.h"

namespace lr {

namespace {

constexpr const char* kSeriesColors[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b"};

// Tick step of 1, 2 or 5 x 10^k giving about `target` intervals over span.
double nice_step(double span, int target) {
  const double raw = span / target;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * p >= raw) return m * p;
  return 10 * p;
}

struct Axis {
  double lo, hi;
  std::vector<double> ticks;
  bool log = false;
  double map(double v, double px_lo, double px_hi) const {
    const double t = log ? (std::log10(v) - std::log10(lo)) / (std::log10(hi) - std::log10(lo)) : (v - lo) / (hi - lo);
    return px_lo + t * (px_hi - px_lo);
  }
};

Axis make_linear_axis(double lo, double hi) {
  if (!(hi > lo)) {
    const double pad = std::max(1e-3, 0.05 * std::abs(lo));
    lo -= pad;
    hi += pad;
  }
  const double step = nice_step(hi - lo, 6);
  Axis a{std::floor(lo / step + 1e-9) * step, std::ceil(hi / step - 1e-9) * step, {}, false};
  for (double t = a.lo; t <= a.hi + 0.5 * step; t += step) a.ticks.push_back(std::abs(t) < 1e-12 * step ? 0.0 : t);
  return a;
}

Axis make_log_axis(double lo, double hi) {
  LR_CHECK(lo > 0 && hi > 0);
  Axis a{std::pow(10.0, std::floor(std::log10(lo))), std::pow(10.0, std::ceil(std::log10(hi))), {}, true};
  if (a.hi <= a.lo) a.hi = a.lo * 10;
  const bool few_decades = a.hi / a.lo <= 1000.5;
  for (double decade = a.lo; decade <= a.hi * 1.0001; decade *= 10) {
    a.ticks.push_back(decade);
    if (few_decades && decade * 2 < a.hi) a.ticks.push_back(decade * 2);
    if (few_decades && decade * 5 < a.hi) a.ticks.push_back(decade * 5);
  }
  return a;
}

std::string tick_label(double v, double step) {
  if (step <= 0) return format_number(v, 6);
  const int decimals = std::clamp(int(-std::floor(std::log10(step) + 1e-9)), 0, 6);
  return format_number(v, decimals);
}

// Rays from the stop centre: `angle_rad` is their angle to the axis in the air gap at
// the stop, in the meridional y-z plane.
struct ChiefRayTracer {
  LensSystem front;  // surfaces in front of the stop, and the stop (last)
  LensSystem rear;   // the stop (first) and the surfaces behind it; film at the paraxial BFD

  // Direction of the chief ray in object space (toward the scene), if it gets through.
  std::optional<Vec3d> object_direction(double angle_rad) const {
    const Vec3d d{0, std::sin(angle_rad), std::cos(angle_rad)};
    const Vec3d stop_centre{0, 0, front.rear_z_mm()};
    LensRay out;
    if (!front.trace_from_film({stop_centre - d * 1e-6, d}, &out).passed()) return std::nullopt;
    return out.direction;
  }
  // Height where the chief ray meets the film (at the BFD), if it gets through.
  std::optional<double> film_height_mm(double angle_rad) const {
    const Vec3d d{0, -std::sin(angle_rad), -std::cos(angle_rad)};
    const Vec3d stop_centre{0, 0, rear.front_z_mm()};
    LensRay out;
    if (!rear.trace_from_scene({stop_centre - d * 1e-6, d}, &out).passed() || !(out.direction.z < 0)) return std::nullopt;
    return out.origin.y - out.origin.z / out.direction.z * out.direction.y;
  }
  std::optional<double> object_angle_rad(double angle_rad) const {
    const auto d = object_direction(angle_rad);
    if (!d || !(d->z > 0)) return std::nullopt;
    return std::atan2(d->y, d->z);
  }
};

// Sub-systems of `lens` split at the stop, with the same vertex spacing and apertures.
ChiefRayTracer make_chief_ray_tracer(const LensSystem& lens, double bfd_mm) {
  const LensPrescription& full = lens.prescription();
  const int stop = lens.stop_index();
  LensPrescription front = full, rear = full;
  front.surfaces.assign(full.surfaces.begin(), full.surfaces.begin() + stop + 1);
  front.surfaces.back().thickness_mm = 0;
  front.stop_index = stop;
  rear.surfaces.assign(full.surfaces.begin() + stop, full.surfaces.end());
  rear.stop_index = 0;
  // The front part's "film distance" only places it on the axis; 1 mm keeps it positive.
  return {LensSystem(front, 1.0, lens.stop_diameter_mm()), LensSystem(rear, bfd_mm, lens.stop_diameter_mm())};
}

}  // namespace

std::string render_chart_svg(const Chart& chart) {
  const double width = 920, height = 520;
  const double left = 80, right = 620, top = 60, bottom = 450;
  double x_lo = std::numeric_limits<double>::infinity(), x_hi = -x_lo, y_lo = x_lo, y_hi = -x_lo;
  for (const ChartSeries& s : chart.series) {
    LR_CHECK(s.x.size() == s.y.size());
    for (size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i]) || (chart.log_y && s.y[i] <= 0)) continue;
      x_lo = std::min(x_lo, s.x[i]);
      x_hi = std::max(x_hi, s.x[i]);
      y_lo = std::min(y_lo, s.y[i]);
      y_hi = std::max(y_hi, s.y[i]);
    }
  }
  if (!std::isfinite(x_lo)) x_lo = 0, x_hi = 1, y_lo = chart.log_y ? 1 : 0, y_hi = chart.log_y ? 10 : 1;
  const Axis xa = make_linear_axis(x_lo, x_hi);
  const Axis ya = chart.log_y ? make_log_axis(y_lo, y_hi) : make_linear_axis(std::min(y_lo, 0.0) < 0 ? y_lo : std::min(y_lo, 0.0), y_hi);
  const auto px = [&](double x, double y) { return Vec2d{xa.map(x, left, right), ya.map(y, bottom, top)}; };

  SvgWriter svg(width, height, chart.title);
  svg.text({left, 30}, chart.title, "class=\"title\" font-size=\"16\" font-weight=\"bold\"");
  svg.rect({left, top}, {right - left, bottom - top}, "class=\"plot-area\" fill=\"none\" stroke=\"#000000\"");

  const double x_step = xa.ticks.size() > 1 ? xa.ticks[1] - xa.ticks[0] : 0;
  svg.begin_group("class=\"x-ticks\" font-size=\"11\" text-anchor=\"middle\"");
  for (double t : xa.ticks) {
    const Vec2d p = px(t, ya.lo);
    svg.line({p.x, top}, {p.x, bottom}, "stroke=\"#e4e4e4\"");
    svg.line(p, p + Vec2d{0, 5}, "stroke=\"#000000\"");
    svg.text(p + Vec2d{0, 18}, tick_label(t, x_step), "class=\"tick-label\"");
  }
  svg.end_group();
  const double y_step = ya.log ? 0 : (ya.ticks.size() > 1 ? ya.ticks[1] - ya.ticks[0] : 0);
  svg.begin_group("class=\"y-ticks\" font-size=\"11\" text-anchor=\"end\"");
  for (double t : ya.ticks) {
    const Vec2d p = px(xa.lo, t);
    svg.line({left, p.y}, {right, p.y}, "stroke=\"#e4e4e4\"");
    svg.line(p, p - Vec2d{5, 0}, "stroke=\"#000000\"");
    svg.text(p + Vec2d{-8, 4}, ya.log ? format_number(t, 3) : tick_label(t, y_step), "class=\"tick-label\"");
  }
  svg.end_group();
  svg.text({0.5 * (left + right), bottom + 45}, chart.x_label, "class=\"axis-label x\" font-size=\"13\" text-anchor=\"middle\"");
  const Vec2d ylab{22, 0.5 * (top + bottom)};
  svg.text(ylab, chart.y_label,
           "class=\"axis-label y\" font-size=\"13\" text-anchor=\"middle\" transform=\"rotate(-90 " +
               format_number(ylab.x, 1) + " " + format_number(ylab.y, 1) + ")\"");

  for (size_t k = 0; k < chart.series.size(); ++k) {
    const ChartSeries& s = chart.series[k];
    std::vector<Vec2d> pts;
    for (size_t i = 0; i < s.x.size(); ++i)
      if (std::isfinite(s.x[i]) && std::isfinite(s.y[i]) && (!chart.log_y || s.y[i] > 0) && s.y[i] >= ya.lo * (1 - 1e-12) - 1e-300 &&
          s.y[i] <= ya.hi * (1 + 1e-12) + 1e-300)
        pts.push_back(px(s.x[i], s.y[i]));
    const std::string color = kSeriesColors[k % std::size(kSeriesColors)];
    svg.polyline(pts, "class=\"series\" data-label=\"" + escape_xml(s.label) + "\" stroke=\"" + color +
                          "\" stroke-width=\"2\"" + (s.dashed ? " stroke-dasharray=\"6 4\"" : ""));
  }
  svg.begin_group("class=\"legend\" font-size=\"12\"");
  for (size_t k = 0; k < chart.series.size(); ++k) {
    const double y = top + 10 + 20.0 * k;
    const std::string color = kSeriesColors[k % std::size(kSeriesColors)];
    svg.line({right + 15, y}, {right + 45, y},
             "stroke=\"" + color + "\" stroke-width=\"2\"" + (chart.series[k].dashed ? " stroke-dasharray=\"6 4\"" : ""));
    svg.text({right + 52, y + 4}, chart.series[k].label, "class=\"legend-label\"");
  }
  svg.end_group();
  return svg.finish();
}

std::string render_chart_csv(const Chart& chart) {
  std::string out;
  for (size_t i = 0; i < chart.csv_header.size(); ++i) out += (i ? "," : "") + chart.csv_header[i];
  out += '\n';
  char buffer[40];
  for (const auto& row : chart.csv_rows) {
    LR_CHECK(row.size() == chart.csv_header.size());
    for (size_t i = 0; i < row.size(); ++i) {
      std::snprintf(buffer, sizeof buffer, "%.9g", row[i]);
      out += (i ? "," : "") + std::string(buffer);
    }
    out += '\n';
  }
  return out;
}

RelativeIllumination compute_relative_illumination(const LensSystem& lens, double max_film_radius_mm, int positions,
                                                   int rays_per_axis) {
  LR_CHECK(positions >= 2 && rays_per_axis >= 1 && max_film_radius_mm > 0);
  const double d = lens.film_distance_mm();
  RelativeIllumination result;
  for (int k = 0; k < positions; ++k) {
    const double r = max_film_radius_mm * k / (positions - 1);
    const Vec3d film{0, r, 0};
    const double aim = rear_aim_radius_mm(lens, r);
    double sum_cos4 = 0;
    int passed = 0;
    // A Fibonacci (golden-angle) spiral of N equal-area points on the disk: point k at radius
    // sqrt((k + 1/2) / N) and angle k times the golden angle, so the plain average estimates
    // the integral over the disk. Unlike a concentric-mapped grid, whose points lie on
    // rays_per_axis / 2 rings, every point has its own radius: a circular pupil edge then
    // costs ~1/N of the area instead of up to a ring's width (1 % at the centre of the
    // telephoto at 160 points per axis, where a grid put the centre below its neighbours).
    const int count = rays_per_axis * rays_per_axis;
    const double golden_angle = std::numbers::pi * (3 - std::sqrt(5.0));
    for (int k = 0; k < count; ++k) {
      const double rho = aim * std::sqrt((k + 0.5) / count), phi = golden_angle * k;
      const Vec3d dir = normalize(Vec3d{rho * std::cos(phi), rho * std::sin(phi), d} - film);
      if (lens.trace_from_film({film, dir}, nullptr).passed()) {
        const double c2 = dir.z * dir.z;
        sum_cos4 += c2 * c2;
        ++passed;
      }
    }
    const double n = count;
    // E = A / d^2 * mean(cos^4 theta) over the disk of area A (Kolb et al. 1995, eq. 4).
    result.film_radius_mm.push_back(r);
    result.irradiance.push_back(std::numbers::pi * aim * aim / (d * d) * sum_cos4 / n);
    result.pass_fraction.push_back(passed / n);
  }
  const double centre = result.irradiance.front();
  for (double e : result.irradiance) result.relative.push_back(centre > 0 ? e / centre : 0.0);
  return result;
}

std::optional<LensRay> find_chief_ray(const LensSystem& lens, double field_angle_rad) {
  const ChiefRayTracer tracer = make_chief_ray_tracer(lens, lens.film_distance_mm());
  // Bracket [0, hi] of angles at the stop whose rays get through the front group.
  const double step = 0.25 * std::numbers::pi / 180;
  double hi = 0;
  while (hi + step < 0.5 * std::numbers::pi && tracer.object_angle_rad(hi + step)) hi += step;
  const auto top = tracer.object_angle_rad(hi);
  if (!top || std::abs(field_angle_rad) > *top) return std::nullopt;
  const double target = std::abs(field_angle_rad);
  double lo = 0;
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (*tracer.object_angle_rad(mid) < target ? lo : hi) = mid;
  }
  // Trace out of the front group from the stop centre, then reverse the ray.
  const double a = std::copysign(0.5 * (lo + hi), field_angle_rad);
  const Vec3d d{0, std::sin(a), std::cos(a)};
  LensRay out;
  if (!tracer.front.trace_from_film({Vec3d{0, 0, tracer.front.rear_z_mm()} - d * 1e-6, d}, &out).passed())
    return std::nullopt;
  // Move the origin to the plane 1 mm in front of the front vertex, in the full lens's frame.
  const double shift = lens.stop_index() >= 0 ? lens.surfaces()[lens.stop_index()].vertex_z_mm - tracer.front.rear_z_mm() : 0;
  const Vec3d origin{out.origin.x, out.origin.y, out.origin.z + shift};
  const double t = (lens.front_z_mm() + 1.0 - origin.z) / out.direction.z;
  const LensRay chief{origin + out.direction * t, -out.direction};
  if (!lens.trace_from_scene(chief, nullptr).passed()) return std::nullopt;
  return chief;
}

ChiefRayDistortion compute_chief_ray_distortion(const LensSystem& lens, double max_film_radius_mm, int count) {
  LR_CHECK(count >= 2 && max_film_radius_mm > 0);
  const ParaxialProperties paraxial = compute_paraxial_properties(lens);
  const ChiefRayTracer tracer = make_chief_ray_tracer(lens, paraxial.bfd_mm);
  const auto usable = [&](double stop_angle) {
    const auto h = tracer.film_height_mm(stop_angle);
    return tracer.object_angle_rad(stop_angle).has_value() && h.has_value() && std::abs(*h) <= max_film_radius_mm;
  };
  // Largest angle at the stop whose chief ray gets through and stays on the film: step out,
  // then bisect the boundary.
  const double step = 0.25 * std::numbers::pi / 180;
  double good = 0, bad = -1;
  for (double a = step; a < 0.5 * std::numbers::pi; a += step) {
    if (!usable(a)) {
      bad = a;
      break;
    }
    good = a;
  }
  if (bad > 0)
    for (int it = 0; it < 40; ++it) {
      const double mid = 0.5 * (good + bad);
      (usable(mid) ? good : bad) = mid;
    }
  ChiefRayDistortion result;
  const auto max_object_angle = tracer.object_angle_rad(good);
  if (!max_object_angle || good == 0) return result;
  for (int k = 0; k < count; ++k) {
    const double theta = *max_object_angle * k / (count - 1);
    // Invert the monotonic map (angle at the stop) -> (object angle) by bisection.
    double lo = 0, hi = good;
    for (int it = 0; it < 60; ++it) {
      const double mid = 0.5 * (lo + hi);
      (*tracer.object_angle_rad(mid) < theta ? lo : hi) = mid;
    }
    const double stop_angle = 0.5 * (lo + hi);
    // The image is inverted: report heights as magnitudes.
    const double real = std::abs(*tracer.film_height_mm(stop_angle));
    const double par = paraxial.efl_mm * std::tan(theta);
    result.field_angle_deg.push_back(theta * 180 / std::numbers::pi);
    result.paraxial_height_mm.push_back(par);
    result.real_height_mm.push_back(real);
    result.distortion_percent.push_back(k == 0 ? 0.0 : 100 * (real - par) / par);
  }
  return result;
}

Chart make_vignetting_chart(const LensSystem& lens, double film_diagonal_mm) {
  constexpr int kPositions = 36, kRaysPerAxis = 160;
  const double half = 0.5 * film_diagonal_mm;
  const RelativeIllumination ri = compute_relative_illumination(lens, half, kPositions, kRaysPerAxis);
  const ParaxialProperties paraxial = compute_paraxial_properties(lens);
  // Natural vignetting of an aberration-free lens: cos^4 of the angle under which the film
  // point sees the centre of the paraxial exit pupil.
  const double pupil_distance = lens.film_distance_mm() - paraxial.exit_pupil_position_mm;
  Chart chart;
  chart.title = "Relative illumination of " + lens.prescription().name + " (film " +
                format_number(lens.film_distance_mm(), 3) + " mm, stop " + format_number(lens.stop_diameter_mm(), 3) +
                " mm)";
  chart.x_label = "film position from the centre (mm)";
  chart.y_label = "relative illumination (1 = centre)";
  ChartSeries real{"real rays, cos^4-weighted", ri.film_radius_mm, ri.relative, false};
  ChartSeries cos4{"cos^4 law, paraxial exit pupil", ri.film_radius_mm, {}, true};
  chart.csv_header = {"film_radius_mm", "relative_illumination", "irradiance_per_unit_radiance", "pass_fraction",
                      "cos4_reference"};
  for (size_t i = 0; i < ri.film_radius_mm.size(); ++i) {
    const double c = std::cos(std::atan2(ri.film_radius_mm[i], pupil_distance));
    const double c4 = std::abs(pupil_distance) > 1e-9 ? c * c * c * c : 1.0;
    cos4.y.push_back(c4);
    chart.csv_rows.push_back({ri.film_radius_mm[i], ri.relative[i], ri.irradiance[i], ri.pass_fraction[i], c4});
  }
  chart.series = {real, cos4};
  return chart;
}

Chart make_distortion_chart(const LensSystem& lens, double film_diagonal_mm) {
  const ChiefRayDistortion cr = compute_chief_ray_distortion(lens, 0.5 * film_diagonal_mm, 41);
  Chart chart;
  chart.title = "Chief-ray image height of " + lens.prescription().name + " (object at infinity, film at the BFD)";
  chart.x_label = "field angle in object space (degrees)";
  chart.y_label = "image height on the film (mm)";
  ChartSeries real{"real chief ray", cr.field_angle_deg, cr.real_height_mm, false};
  ChartSeries par{"paraxial: EFL tan(angle)", cr.field_angle_deg, cr.paraxial_height_mm, true};
  chart.series = {real, par};
  chart.csv_header = {"field_angle_deg", "paraxial_height_mm", "real_height_mm", "distortion_percent"};
  for (size_t i = 0; i < cr.field_angle_deg.size(); ++i)
    chart.csv_rows.push_back({cr.field_angle_deg[i], cr.paraxial_height_mm[i], cr.real_height_mm[i], cr.distortion_percent[i]});
  return chart;
}

Chart make_focus_chart(const LensSystem& lens) {
  const ParaxialProperties p = compute_paraxial_properties(lens);
  const double efl_m = p.efl_mm * 1e-3;
  // Closest focus plotted: 10 EFL, or as close as the lens can focus.
  double near_m = 10 * efl_m;
  double d_near = 0;
  for (int attempt = 0; attempt < 20; ++attempt, near_m *= 1.5) {
    try {
      d_near = film_distance_for_focus(lens, near_m);
      break;
    } catch (const InputError&) {
      d_near = 0;
    }
  }
  const double d_inf = infinity_focus_film_distance(lens);
  Chart chart;
  chart.title = "Focused distance against film distance, " + lens.prescription().name;
  chart.x_label = "film distance, rear vertex to film (mm)";
  chart.y_label = "focused object distance from the film plane (m)";
  chart.log_y = true;
  chart.csv_header = {"film_distance_mm", "focus_distance_m", "paraxial_thick_lens_m"};
  ChartSeries real{"lens focus (lens_analysis)", {}, {}, false};
  ChartSeries gauss{"thick lens 1/s + 1/s' = 1/f", {}, {}, true};
  if (!(d_near > d_inf)) return chart;
  constexpr int kCount = 60;
  for (int k = 0; k < kCount; ++k) {
    // Far from the lens the focus distance goes as 1 / (film - infinity film): even steps in
    // log(film - infinity film) over three decades spread the points over the log axis.
    const double t = double(k) / (kCount - 1);
    const double film = d_inf + (d_near - d_inf) * std::pow(10.0, -3.0 * (1.0 - t));
    const double focus = focus_distance_for_film(lens, film);
    // Gauss: image distance s' from the rear principal plane H' (rear vertex + rear_pp,
    // positive toward the film), object distance s in front of H, plus the H-H' gap.
    const double s_img = film - p.rear_principal_plane_mm;
    const double s_obj = 1.0 / (1.0 / p.efl_mm - 1.0 / s_img);
    const double z_h = lens.front_z_mm() - lens.film_distance_mm() + film - p.front_principal_plane_mm;
    const double gauss_m = (z_h + s_obj) * 1e-3;
    real.x.push_back(film);
    real.y.push_back(focus);
    gauss.x.push_back(film);
    gauss.y.push_back(gauss_m);
    chart.csv_rows.push_back({film, focus, gauss_m});
  }
  chart.series = {real, gauss};
  return chart;
}

}  // namespace lr
