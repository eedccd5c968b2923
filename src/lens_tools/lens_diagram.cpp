#include "lens_tools/lens_diagram.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "core/error.h"
#include "core/sampling.h"
#include "core/spectrum.h"
#include "lens_tools/svg.h"

namespace lr {

namespace {

constexpr const char* kFieldColors[] = {"#1f77b4", "#2ca02c", "#17becf", "#8c564b", "#e377c2", "#bcbd22"};

const char* field_color(size_t i) { return kFieldColors[i % std::size(kFieldColors)]; }

constexpr const char* kGhostColors[] = {"#d62728", "#9467bd", "#ff7f0e", "#e377c2", "#7f7f7f"};
const char* ghost_color(size_t i) { return kGhostColors[i % std::size(kGhostColors)]; }

// The colour of monochromatic light: CIE 1931 matching functions at the nearest tabulated
// nanometre to linear sRGB, out-of-gamut negatives clipped, scaled to the largest channel,
// sRGB-encoded (gamma 1/2.4 approximation).
std::string wavelength_color(double nm) {
  const int i = std::clamp(int(std::lround(nm - kSpectrumMin_nm)), 0, kSpectrumBins);
  Vec3d rgb = linear_srgb_from_xyz(cie_1931_table_xyz(i));
  rgb = {std::max(rgb.x, 0.0), std::max(rgb.y, 0.0), std::max(rgb.z, 0.0)};
  const double top = std::max({rgb.x, rgb.y, rgb.z, 1e-12});
  char hex[8];
  auto channel = [&](double v) { return int(std::lround(255 * std::pow(v / top, 1 / 2.2))); };
  std::snprintf(hex, sizeof hex, "#%02x%02x%02x", channel(rgb.x), channel(rgb.y), channel(rgb.z));
  return hex;
}

const char* fate_color(RayFate fate) {
  switch (fate) {
    case RayFate::BlockedByRim: return "#d62728";
    case RayFate::BlockedByStop: return "#ff7f0e";
    case RayFate::TotalInternalReflection: return "#9467bd";
    case RayFate::MissedSurface: return "#555555";
    case RayFate::LeftBackward: return "#17becf";
    case RayFate::Passed: break;
  }
  return "#000000";
}

const char* fate_description(RayFate fate) {
  switch (fate) {
    case RayFate::BlockedByRim: return "dead end: outside a clear aperture (rim)";
    case RayFate::BlockedByStop: return "dead end: outside the stop";
    case RayFate::TotalInternalReflection: return "dead end: total internal reflection";
    case RayFate::MissedSurface: return "dead end: missed a surface";
    case RayFate::LeftBackward: return "dead end: reflected back out of the lens";
    case RayFate::Passed: break;
  }
  return "passed";
}

constexpr RayFate kDeathFates[] = {RayFate::BlockedByRim, RayFate::BlockedByStop, RayFate::TotalInternalReflection,
                                   RayFate::MissedSurface};

bool is_air(double ior) { return std::abs(ior - 1.0) < 1e-9; }

std::string lens_title(const LensSystem& lens) {
  return lens.prescription().name + ": film " + format_number(lens.film_distance_mm(), 3) + " mm, stop " +
         format_number(lens.stop_diameter_mm(), 3) + " mm (open " + format_number(lens.max_stop_diameter_mm(), 3) +
         " mm)";
}

// The point where the drawn ray dies: LensSystem records the hit outside the aperture,
// or, for a missed surface, the ray's origin at that step.
Vec3d death_point(const DrawnRay& ray) { return ray.path.empty() ? ray.film_point : ray.path.back().point; }

}  // namespace

double surface_z_at_height_mm(const LensSystem::Surface& s, double height_mm) {
  return s.vertex_z_mm - s.shape.sag_toward_film_mm(height_mm);
}

std::vector<ElementOutline> compute_element_outlines(const LensSystem& lens) {
  const auto surfaces = lens.surfaces();
  std::vector<ElementOutline> elements;
  constexpr int kCapSteps = 48;
  for (size_t i = 0; i + 1 < surfaces.size(); ++i) {
    const auto& front = surfaces[i];
    const auto& rear = surfaces[i + 1];
    if (is_air(front.ior_behind) || front.is_stop) continue;
    ElementOutline e{.front_surface = int(i), .rear_surface = int(i + 1), .ior = front.ior_behind, .points = {}};
    const double a_front = front.aperture_radius_mm;
    const double a_rear = rear.aperture_radius_mm;
    const double edge = std::max(a_front, a_rear);
    for (int k = 0; k <= kCapSteps; ++k) {  // front cap, bottom to top
      const double y = a_front * (2.0 * k / kCapSteps - 1.0);
      e.points.push_back({surface_z_at_height_mm(front, y), y});
    }
    const double z_front_rim = surface_z_at_height_mm(front, a_front);
    const double z_rear_rim = surface_z_at_height_mm(rear, a_rear);
    if (a_front < edge) e.points.push_back({z_front_rim, edge});
    if (a_rear < edge) e.points.push_back({z_rear_rim, edge});
    for (int k = 0; k <= kCapSteps; ++k) {  // rear cap, top to bottom
      const double y = a_rear * (1.0 - 2.0 * k / kCapSteps);
      e.points.push_back({surface_z_at_height_mm(rear, y), y});
    }
    if (a_rear < edge) e.points.push_back({z_rear_rim, -edge});
    if (a_front < edge) e.points.push_back({z_front_rim, -edge});
    elements.push_back(std::move(e));
  }
  return elements;
}

double rear_aim_radius_mm(const LensSystem& lens, double film_radius_mm) {
  const auto& rear = lens.surfaces().back();
  const double d = lens.film_distance_mm();
  const double h = std::abs(film_radius_mm);
  const double a = rear.aperture_radius_mm;
  double bound = 0;
  constexpr int kSteps = 64;
  for (int k = 0; k <= kSteps; ++k) {
    const double r = a * k / kSteps;
    const double ratio = d / surface_z_at_height_mm(rear, r);
    bound = std::max(bound, h * std::abs(1.0 - ratio) + r * ratio);
  }
  // The sampled maximum of a smooth function: 1% covers the curvature between samples.
  return 1.01 * bound;
}

std::vector<DrawnRay> trace_meridional_fan(const LensSystem& lens, double film_height_mm, int ray_count) {
  LR_CHECK(ray_count >= 1);
  const auto& rear = lens.surfaces().back();
  const double a = rear.aperture_radius_mm;
  std::vector<DrawnRay> rays;
  for (int j = 0; j < ray_count; ++j) {
    // Just inside the rim, so the outermost rays are not lost to rounding at the rear rim.
    const double y = ray_count == 1 ? 0.0 : 0.999 * a * (2.0 * j / (ray_count - 1) - 1.0);
    DrawnRay ray;
    ray.film_point = {0, film_height_mm, 0};
    const Vec3d target{0, y, surface_z_at_height_mm(rear, y)};
    ray.outcome = lens.trace_from_film({ray.film_point, normalize(target - ray.film_point)}, &ray.exit, &ray.path);
    rays.push_back(std::move(ray));
  }
  return rays;
}

// The iris as seen from the film (issue 11) in a size x size box at `corner`: the fully open
// stop's circle (dashed), the opening (class "iris"), its corners' circle (dotted), and a
// caption with the blades, the rotation and the equivalent diameter.
void draw_iris_inset(SvgWriter& svg, const Iris& iris, Vec2d corner, double size) {
  const double scale = 0.5 * (size - 10) / iris.housing_radius_mm();
  const Vec2d c = corner + Vec2d{0.5 * size, 0.5 * size};
  // Seen from the film: +x right, +y up (SVG y grows downward).
  const auto to_px = [&](Vec2d p) { return Vec2d{c.x + p.x * scale, c.y - p.y * scale}; };
  svg.begin_group("class=\"iris-inset\"");
  svg.rect(corner, {size, size}, "fill=\"#ffffff\" stroke=\"#888888\" stroke-width=\"0.5\"");
  svg.circle(c, iris.housing_radius_mm() * scale, "class=\"housing\" fill=\"#444444\" stroke=\"#000000\" stroke-dasharray=\"4 2\"");
  std::vector<Vec2d> px;
  for (Vec2d p : iris.outline(360)) px.push_back(to_px(p));
  svg.polygon(px, "class=\"iris\" fill=\"#fff6d0\" stroke=\"#000000\" stroke-width=\"1\"");
  if (iris.has_blades())
    svg.circle(c, std::min(iris.circumradius_mm(), iris.housing_radius_mm()) * scale,
               "fill=\"none\" stroke=\"#b00000\" stroke-width=\"0.6\" stroke-dasharray=\"1 2\"");
  const IrisShape& s = iris.shape();
  const std::string caption = s.blades == 0 ? std::string("circular stop")
                                            : std::to_string(s.blades) + " blades, " + format_number(s.rotation_deg, 1) +
                                                  " deg, curvature " + format_number(s.curvature, 2);
  svg.text(corner + Vec2d{0, size + 14}, "iris seen from the film: " + caption, "font-size=\"11\"");
  svg.text(corner + Vec2d{0, size + 28},
           "area of a " + format_number(iris.equivalent_diameter_mm(), 2) + " mm circle" +
               (iris.mask() ? "; mask " + iris.mask()->name() : std::string()),
           "font-size=\"11\"");
  svg.end_group();
}

std::string draw_lens_cross_section_svg(const LensSystem& lens, const LensDrawingOptions& options) {
  LR_CHECK(options.rays_per_fan >= 1 && options.film_diagonal_mm > 0);
  const auto surfaces = lens.surfaces();
  const double half_diagonal = 0.5 * options.film_diagonal_mm;
  double max_aperture = 0;
  for (const auto& s : surfaces) max_aperture = std::max(max_aperture, s.aperture_radius_mm);
  const double front_z = lens.front_z_mm();
  const double extension = 0.25 * std::max(lens.total_track_mm(), 0.5 * front_z);
  const double z_min = -0.04 * (front_z + extension);
  const double z_max = front_z + extension;
  // Trace the fans first: the legend lists only the fates that occur, and the picture must
  // hold every hit (rays blocked by the stop die where they cross its plane, which can be
  // well outside the glass).
  std::vector<std::vector<DrawnRay>> fans;
  std::vector<std::string> fan_colors;
  int passed = 0, total = 0;
  bool fate_seen[5] = {};
  const double y_lens = std::max(max_aperture, half_diagonal);
  double y_hits = 0, y_stop_deaths = 0;
  const std::vector<double> fan_wavelengths = options.wavelengths_nm.empty() ? std::vector<double>{0.0} : options.wavelengths_nm;
  for (size_t field = 0; field < options.field_fractions.size(); ++field) {
    for (double nm : fan_wavelengths) {
      const double film_height = options.field_fractions[field] * half_diagonal;
      fans.push_back(trace_meridional_fan(nm > 0 ? lens.at_wavelength(nm) : lens, film_height, options.rays_per_fan));
      fan_colors.push_back(nm > 0 ? wavelength_color(nm) : field_color(field));
      for (const DrawnRay& r : fans.back()) {
        ++total;
        passed += r.outcome.passed();
        fate_seen[int(r.outcome.fate)] = true;
        for (const LensHit& h : r.path) {
          y_hits = std::max(y_hits, std::abs(h.point.y));
          if (h.fate == RayFate::BlockedByStop) y_stop_deaths = std::max(y_stop_deaths, std::abs(h.point.y));
        }
      }
    }
  }
  int ghost_rays = 0;
  for (const LensDrawingOptions::GhostFan& fan : options.ghost_fans)
    for (const auto& ray : fan.rays) {
      ++ghost_rays;
      for (size_t k = 1; k < ray.size(); ++k) y_hits = std::max(y_hits, std::abs(ray[k].y));
    }
  const double y_ext = 1.1 * std::max(1.05 * y_lens, std::min(y_hits, 2.5 * y_lens));
  const double scale = std::min(1000.0 / (z_max - z_min), 560.0 / (2 * y_ext));
  const double margin = 40, top = 70;
  const double draw_w = (z_max - z_min) * scale, draw_h = 2 * y_ext * scale;
  const auto to_px = [&](double z, double y) { return Vec2d{margin + (z_max - z) * scale, top + (y_ext - y) * scale}; };
  int legend_lines = int(options.field_fractions.size() + options.wavelengths_nm.size() + options.ghost_fans.size()) + 1;
  for (RayFate f : kDeathFates) legend_lines += fate_seen[int(f)];
  const double legend_top = top + draw_h + 50;
  const Iris* iris = lens.iris();  // drawn in an inset beside the legend
  const double width = std::max(draw_w + 2 * margin, iris ? 820.0 : 640.0);
  const double height = std::max(legend_top + 18.0 * legend_lines + 20, iris ? legend_top + 190 : 0.0);

  SvgWriter svg(width, height, "Cross-section of " + lens_title(lens));
  svg.text({margin, 24}, "Cross-section of " + lens_title(lens), "class=\"title\" font-size=\"16\" font-weight=\"bold\"");
  std::string subtitle = "to scale; scene on the left, film on the right";
  if (total > 0) subtitle += "; " + std::to_string(passed) + " of " + std::to_string(total) + " rays pass";
  if (!options.ghost_fans.empty())
    subtitle += "; " + std::to_string(ghost_rays) + " ghost rays from a point at infinity, reflected twice inside the lens";
  svg.text({margin, 44}, subtitle, "font-size=\"12\" fill=\"#444444\"");

  // Optical axis from behind the film to the extension in front of the lens.
  svg.line(to_px(z_min, 0), to_px(z_max, 0), "class=\"axis\" stroke=\"#888888\" stroke-width=\"1\" stroke-dasharray=\"8 4 2 4\"");

  svg.begin_group("class=\"elements\" stroke=\"#1a3d6b\" stroke-width=\"1.5\" fill=\"#cfe3f7\" fill-opacity=\"0.6\"");
  for (const ElementOutline& e : compute_element_outlines(lens)) {
    std::vector<Vec2d> px;
    for (Vec2d p : e.points) px.push_back(to_px(p.x, p.y));
    svg.path(svg_path_data(px, true), "class=\"element\" data-surfaces=\"" + std::to_string(e.front_surface) + "-" +
                                          std::to_string(e.rear_surface) + "\" data-ior=\"" +
                                          format_number(e.ior, 4) + "\"");
  }
  svg.end_group();

  // The stop: a line across the beam with a gap of the current diameter. Its plane is opaque
  // outside the gap, so the bars reach past every ray that dies on it (the marks sit on a
  // bar, and the label clears them), within the drawing.
  // With an iris the gap is the opening's extent along +y and -y (the meridional section).
  const auto& stop = surfaces[lens.stop_index()];
  const double stop_r = stop.aperture_radius_mm;
  const double stop_outer = std::min(
      std::max({0.5 * 1.4 * lens.max_stop_diameter_mm(), stop_r + 0.1 * y_ext, y_stop_deaths + 0.03 * y_ext}),
      0.97 * y_ext);
  for (double sign : {1.0, -1.0}) {
    const double gap = iris ? iris->boundary_radius_mm(sign * 0.5 * std::numbers::pi) : stop_r;
    svg.line(to_px(stop.vertex_z_mm, sign * gap), to_px(stop.vertex_z_mm, sign * stop_outer),
             "class=\"stop\" stroke=\"#000000\" stroke-width=\"3\"");
  }
  if (iris) draw_iris_inset(svg, *iris, {width - margin - 150, legend_top - 6}, 150);
  svg.text(to_px(stop.vertex_z_mm, stop_outer) - Vec2d{0, 6}, "stop", "font-size=\"12\" text-anchor=\"middle\"");

  // The film plane, as tall as the film diagonal.
  svg.line(to_px(0, half_diagonal), to_px(0, -half_diagonal), "class=\"film\" stroke=\"#000000\" stroke-width=\"2.5\"");
  svg.text(to_px(0, -half_diagonal) + Vec2d{0, 16}, "film", "font-size=\"12\" text-anchor=\"middle\"");

  // Rays, drawn to where they die; passing rays continue a little into the scene.
  for (size_t f = 0; f < fans.size(); ++f) {
    svg.begin_group("class=\"fan\" stroke=\"" + fan_colors[f] + "\" stroke-width=\"0.9\"");
    for (const DrawnRay& r : fans[f]) {
      std::vector<Vec2d> px{to_px(r.film_point.z, r.film_point.y)};
      // A miss is recorded at the ray's origin for that step, i.e. the previous hit.
      for (const LensHit& hit : r.path)
        if (hit.fate != RayFate::MissedSurface) px.push_back(to_px(hit.point.z, hit.point.y));
      if (r.outcome.passed() && r.exit.direction.z > 0) {
        double t = (z_max - r.exit.origin.z) / r.exit.direction.z;
        if (std::abs(r.exit.direction.y) > 1e-12)
          t = std::min(t, (y_ext - std::copysign(1.0, r.exit.direction.y) * r.exit.origin.y) / std::abs(r.exit.direction.y));
        const Vec3d end = r.exit.origin + r.exit.direction * std::max(t, 0.0);
        px.push_back(to_px(end.z, end.y));
      }
      svg.polyline(px, "class=\"ray\"");
    }
    svg.end_group();
  }
  // Ghost rays: the first segment, from far in front, cut at the drawing's edge.
  for (size_t f = 0; f < options.ghost_fans.size(); ++f) {
    svg.begin_group("class=\"ghost-fan\" stroke=\"" + std::string(ghost_color(f)) + "\" stroke-width=\"0.9\"");
    for (const auto& ray : options.ghost_fans[f].rays) {
      if (ray.size() < 2) continue;
      std::vector<Vec2d> px;
      Vec3d start = ray[0];
      if (start.z > z_max && ray[1].z < z_max) start = ray[1] + (ray[0] - ray[1]) * ((z_max - ray[1].z) / (ray[0].z - ray[1].z));
      px.push_back(to_px(start.z, start.y));
      for (size_t k = 1; k < ray.size(); ++k) px.push_back(to_px(ray[k].z, ray[k].y));
      svg.polyline(px, "class=\"ghost-ray\"");
    }
    svg.end_group();
  }
  for (const auto& fan : fans)
    for (const DrawnRay& r : fan)
      if (!r.outcome.passed()) {
        const Vec3d p = death_point(r);
        svg.cross(to_px(p.z, p.y), 4, std::string("class=\"dead-end\" stroke=\"") + fate_color(r.outcome.fate) +
                                          "\" stroke-width=\"1.6\"");
      }

  // Scale bar: 10 mm.
  const Vec2d bar{margin, top + draw_h + 24};
  svg.line(bar, bar + Vec2d{10 * scale, 0}, "class=\"scale-bar\" stroke=\"#000000\" stroke-width=\"2\"");
  svg.text(bar + Vec2d{10 * scale + 6, 4}, "10 mm", "font-size=\"12\"");

  // Legend.
  double y = legend_top;
  svg.begin_group("class=\"legend\" font-size=\"12\"");
  for (double nm : options.wavelengths_nm) {
    svg.line({margin, y}, {margin + 24, y}, "stroke=\"" + wavelength_color(nm) + "\" stroke-width=\"2\"");
    svg.text({margin + 32, y + 4}, "rays at " + format_number(nm, 1) + " nm", "");
    y += 18;
  }
  for (size_t f = 0; f < options.field_fractions.size(); ++f, y += 18) {
    if (options.wavelengths_nm.empty())
      svg.line({margin, y}, {margin + 24, y}, std::string("stroke=\"") + field_color(f) + "\" stroke-width=\"2\"");
    svg.text({margin + 32, y + 4},
             "rays from film height " + format_number(options.field_fractions[f] * half_diagonal, 2) + " mm (" +
                 format_number(100 * options.field_fractions[f], 0) + "% of the half-diagonal)",
             "");
  }
  for (size_t f = 0; f < options.ghost_fans.size(); ++f, y += 18) {
    svg.line({margin, y}, {margin + 24, y}, std::string("stroke=\"") + ghost_color(f) + "\" stroke-width=\"2\"");
    svg.text({margin + 32, y + 4}, options.ghost_fans[f].label, "");
  }
  for (RayFate fate : kDeathFates) {
    if (!fate_seen[int(fate)]) continue;
    svg.cross({margin + 12, y}, 4, std::string("stroke=\"") + fate_color(fate) + "\" stroke-width=\"1.6\"");
    svg.text({margin + 32, y + 4}, fate_description(fate), "");
    y += 18;
  }
  svg.rect({margin, y - 6}, {24, 12}, "fill=\"#cfe3f7\" stroke=\"#1a3d6b\"");
  svg.text({margin + 32, y + 4}, "glass element; black bars: aperture stop; thick line: film plane", "");
  svg.end_group();
  return svg.finish();
}

std::string draw_lens_hits_3d_svg(const LensSystem& lens, const LensDrawingOptions& options) {
  LR_CHECK(options.rays_per_field_3d >= 1 && options.film_diagonal_mm > 0);
  const auto surfaces = lens.surfaces();
  const double half_diagonal = 0.5 * options.film_diagonal_mm;
  // Orthographic view: the axis runs to the left (scene) and into the page by the azimuth,
  // then the view is tilted down by the elevation.
  const double azimuth = 30.0 * std::numbers::pi / 180, elevation = 20.0 * std::numbers::pi / 180;
  const auto project = [&](Vec3d p) {
    const double u = -p.z * std::cos(azimuth) - p.x * std::sin(azimuth);
    const double depth = -p.z * std::sin(azimuth) + p.x * std::cos(azimuth);
    const double v = p.y * std::cos(elevation) + depth * std::sin(elevation);
    return Vec2d{u, v};
  };

  struct Hit {
    Vec3d point;
    size_t field;
    RayFate fate;  // Passed for a hit the ray went on from
  };
  std::vector<Hit> hits;
  const auto& rear = surfaces.back();
  const int per_axis = std::max(1, int(std::lround(std::sqrt(double(options.rays_per_field_3d)))));
  int passed = 0, total = 0;
  for (size_t f = 0; f < options.field_fractions.size(); ++f) {
    const Vec3d film{0, options.field_fractions[f] * half_diagonal, 0};
    for (int i = 0; i < per_axis; ++i)
      for (int j = 0; j < per_axis; ++j) {
        const Vec2d disk = concentric_sample_disk({(i + 0.5) / per_axis, (j + 0.5) / per_axis});
        const Vec2d xy = disk * (0.999 * rear.aperture_radius_mm);
        const Vec3d target{xy.x, xy.y, surface_z_at_height_mm(rear, std::hypot(xy.x, xy.y))};
        std::vector<LensHit> path;
        const TraceOutcome outcome = lens.trace_from_film({film, normalize(target - film)}, nullptr, &path);
        ++total;
        passed += outcome.passed();
        for (const LensHit& h : path) hits.push_back({h.point, f, h.fate});
      }
  }

  // Rims of every surface (the stop at its current diameter) and the image circle.
  std::vector<std::vector<Vec2d>> rims;
  std::vector<bool> rim_is_stop;
  constexpr int kRimSteps = 72;
  const auto circle = [&](double radius, double z) {
    std::vector<Vec2d> pts;
    for (int k = 0; k <= kRimSteps; ++k) {
      const double phi = 2 * std::numbers::pi * k / kRimSteps;
      pts.push_back(project({radius * std::cos(phi), radius * std::sin(phi), z}));
    }
    return pts;
  };
  for (const auto& s : surfaces) {
    rims.push_back(circle(s.aperture_radius_mm, surface_z_at_height_mm(s, s.aperture_radius_mm)));
    rim_is_stop.push_back(s.is_stop);
    if (s.is_stop && lens.iris()) {
      // The iris's opening in place of the stop's circle (issue 11).
      rims.back().clear();
      std::vector<Vec2d> outline = lens.iris()->outline(360);
      outline.push_back(outline.front());
      for (Vec2d p : outline) rims.back().push_back(project({p.x, p.y, s.vertex_z_mm}));
    }
  }
  const std::vector<Vec2d> film_circle = circle(half_diagonal, 0);

  Vec2d lo{1e300, 1e300}, hi{-1e300, -1e300};
  const auto grow = [&](Vec2d p) {
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y)};
    hi = {std::max(hi.x, p.x), std::max(hi.y, p.y)};
  };
  for (const auto& rim : rims)
    for (Vec2d p : rim) grow(p);
  for (Vec2d p : film_circle) grow(p);
  for (const Hit& h : hits) grow(project(h.point));
  const double scale = std::min(900.0 / std::max(hi.x - lo.x, 1e-9), 560.0 / std::max(hi.y - lo.y, 1e-9));
  const double margin = 40, top = 60;
  const auto to_px = [&](Vec2d p) { return Vec2d{margin + (p.x - lo.x) * scale, top + (hi.y - p.y) * scale}; };
  const double draw_h = (hi.y - lo.y) * scale;
  const double legend_top = top + draw_h + 30;
  const double width = std::max((hi.x - lo.x) * scale + 2 * margin, 640.0);
  const double height = legend_top + 18.0 * (options.field_fractions.size() + 3) + 10;

  SvgWriter svg(width, height, "Surface hits, " + lens_title(lens));
  svg.text({margin, 24}, "Where rays meet the surfaces: " + lens_title(lens),
           "class=\"title\" font-size=\"16\" font-weight=\"bold\"");
  svg.text({margin, 44},
           "oblique view (azimuth 30 deg, elevation 20 deg), scene to the left; " + std::to_string(passed) + " of " +
               std::to_string(total) + " rays pass",
           "font-size=\"12\" fill=\"#444444\"");
  svg.line(to_px(project({0, 0, 0})), to_px(project({0, 0, lens.front_z_mm()})),
           "class=\"axis\" stroke=\"#888888\" stroke-dasharray=\"8 4 2 4\"");
  svg.begin_group("class=\"rims\" fill=\"none\"");
  for (size_t i = 0; i < rims.size(); ++i) {
    std::vector<Vec2d> px;
    for (Vec2d p : rims[i]) px.push_back(to_px(p));
    svg.polyline(px, rim_is_stop[i] ? "class=\"rim stop\" stroke=\"#000000\" stroke-width=\"2\""
                                    : "class=\"rim\" stroke=\"#1a3d6b\" stroke-width=\"1\"");
  }
  {
    std::vector<Vec2d> px;
    for (Vec2d p : film_circle) px.push_back(to_px(p));
    svg.polyline(px, "class=\"film\" stroke=\"#000000\" stroke-width=\"1.5\" stroke-dasharray=\"4 3\"");
  }
  svg.end_group();
  for (size_t f = 0; f < options.field_fractions.size(); ++f) {
    svg.begin_group(std::string("class=\"hits\" fill=\"") + field_color(f) + "\" fill-opacity=\"0.7\"");
    for (const Hit& h : hits)
      if (h.field == f && h.fate == RayFate::Passed) svg.circle(to_px(project(h.point)), 1.3, "class=\"hit\"");
    svg.end_group();
  }
  for (const Hit& h : hits)
    if (h.fate != RayFate::Passed)
      svg.cross(to_px(project(h.point)), 2.5,
                std::string("class=\"dead-end\" stroke=\"") + fate_color(h.fate) + "\" stroke-width=\"1\"");

  double y = legend_top;
  svg.begin_group("class=\"legend\" font-size=\"12\"");
  for (size_t f = 0; f < options.field_fractions.size(); ++f, y += 18) {
    svg.circle({margin + 12, y}, 4, std::string("fill=\"") + field_color(f) + "\"");
    svg.text({margin + 32, y + 4},
             "hits of rays from film height " + format_number(options.field_fractions[f] * half_diagonal, 2) +
                 " mm (" + std::to_string(per_axis * per_axis) + " rays)",
             "");
  }
  svg.cross({margin + 12, y}, 4, "stroke=\"#d62728\" stroke-width=\"1.6\"");
  svg.text({margin + 32, y + 4}, "dead end (red: rim, orange: stop, purple: total internal reflection)", "");
  y += 18;
  svg.line({margin, y}, {margin + 24, y}, "stroke=\"#1a3d6b\"");
  svg.text({margin + 32, y + 4}, "clear-aperture rims (black: stop); dashed: image circle on the film", "");
  svg.end_group();
  return svg.finish();
}

}  // namespace lr
