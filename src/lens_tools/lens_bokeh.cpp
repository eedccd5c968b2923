#include "lens_tools/lens_bokeh.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/error.h"
#include "core/rng.h"
#include "core/sampling.h"
#include "lens_tools/lens_diagram.h"
#include "lens_tools/svg.h"
#include "pupils/exit_pupil.h"

namespace lr {

namespace {

// Where a ray leaving the rear element toward the film meets it (z = 0).
Vec2d film_hit(const LensRay& out) {
  const double t = -out.origin.z / out.direction.z;
  return {out.origin.x + t * out.direction.x, out.origin.y + t * out.direction.y};
}

// Radius of the disk on the front vertex's plane through which every ray from `point` that
// meets the front cap inside its rim passes: the rim lies off that plane by the cap's sag,
// so an oblique ray to it crosses the plane up to sag tan(theta) beyond the rim's radius.
double front_aim_radius_mm(const LensSystem& lens, Vec3d point) {
  const LensSystem::Surface& front = lens.surfaces().front();
  const double a = front.aperture_radius_mm;
  const double sag = std::abs(front.vertex_z_mm - surface_z_at_height_mm(front, a));
  const double tan_theta = (std::hypot(point.x, point.y) + a) / std::max(point.z - front.vertex_z_mm - sag, 1e-9);
  return 1.01 * (a + sag * tan_theta);
}

// Traces `rays` rays from the point to uniform points of that disk; calls on_hit(film
// point, weight) for those that reach the film.
template <class OnHit>
int trace_point_rays(const LensSystem& lens, Vec3d point, int rays, uint64_t seed, OnHit&& on_hit) {
  const LensSystem::Surface& front = lens.surfaces().front();
  const double aim_mm = front_aim_radius_mm(lens, point);
  Pcg32 rng(seed);
  int passed = 0;
  for (int i = 0; i < rays; ++i) {
    const Vec2d q = concentric_sample_disk({rng.next_double(), rng.next_double()}) * aim_mm;
    LensRay out;
    const TraceOutcome o = lens.trace_from_scene({point, normalize(Vec3d{q.x, q.y, front.vertex_z_mm} - point)}, &out);
    if (!o.passed() || !(out.direction.z < 0)) continue;
    ++passed;
    on_hit(film_hit(out), o.transmission);
  }
  return passed;
}

}  // namespace

PointSpread compute_point_spread(const LensSystem& lens, Vec3d point, Vec2d centre, double pixel_mm, int size_px, int rays,
                                 uint64_t seed) {
  LR_CHECK(pixel_mm > 0 && size_px > 0 && rays > 0);
  PointSpread p;
  p.point_lens_mm = point;
  p.centre_film_mm = centre;
  p.pixel_mm = pixel_mm;
  p.size_px = size_px;
  p.values.assign(size_t(size_px) * size_t(size_px), 0.0);
  const int passed = trace_point_rays(lens, point, rays, seed, [&](Vec2d f, double w) {
    // Picture orientation: film -x right, film -y up (row 0 at the top).
    const int col = int(std::floor(0.5 * size_px - (f.x - centre.x) / pixel_mm));
    const int row = int(std::floor(0.5 * size_px + (f.y - centre.y) / pixel_mm));
    if (col >= 0 && row >= 0 && col < size_px && row < size_px) p.values[size_t(row) * size_t(size_px) + size_t(col)] += w / rays;
  });
  p.passed_fraction = double(passed) / rays;
  return p;
}

std::vector<PointSpread> compute_bokeh_panels(const LensSystem& lens, double film_diagonal_mm, double point_distance_m,
                                              int size_px, int rays) {
  const double z = point_distance_m * 1000.0;
  if (!(z > lens.front_z_mm()))
    throw InputError::for_option("--point", "the point must lie in front of the lens (more than " +
                                                format_number(lens.front_z_mm() / 1000.0, 4) + " m from the film)");
  struct Source {
    std::string label;
    Vec3d point;
  };
  std::vector<Source> sources{{"centre", {0, 0, z}}};
  // The picture's top-right corner is film (-x, -y); the film's aspect 3:2.
  const double h = 0.9 * 0.5 * film_diagonal_mm, angle = std::atan2(-2.0, -3.0);
  if (const auto x = find_chief_ray_rear_x_mm(lens, h)) {
    const Vec3d o{h, 0, 0};
    LensRay chief;
    if (lens.trace_from_film({o, normalize(Vec3d{*x, 0, lens.rear_z_mm()} - o)}, &chief).passed() && chief.direction.z > 0) {
      const double t = (z - chief.origin.z) / chief.direction.z;
      const Vec3d e = chief.origin + chief.direction * t;
      const double c = std::cos(angle), s = std::sin(angle);
      sources.push_back({"corner (90% of the half-diagonal)", {c * e.x - s * e.y, s * e.x + c * e.y, e.z}});
    }
  }
  // A first look at each spot: its centre and extent on the film.
  std::vector<Vec2d> centres;
  double extent = 0;
  for (const Source& src : sources) {
    Vec2d lo{1e300, 1e300}, hi{-1e300, -1e300}, sum{0, 0};
    const int n = trace_point_rays(lens, src.point, 20000, 1, [&](Vec2d f, double) {
      lo = {std::min(lo.x, f.x), std::min(lo.y, f.y)};
      hi = {std::max(hi.x, f.x), std::max(hi.y, f.y)};
      sum = sum + f;
    });
    if (n == 0) throw InputError::for_option("--point", "no light from the point at the " + src.label + " reaches the film");
    centres.push_back({0.5 * (lo.x + hi.x), 0.5 * (lo.y + hi.y)});
    extent = std::max({extent, hi.x - lo.x, hi.y - lo.y});
  }
  const double pixel_mm = std::max(extent, 1e-6) / (0.8 * size_px);
  std::vector<PointSpread> panels;
  for (size_t i = 0; i < sources.size(); ++i) {
    panels.push_back(compute_point_spread(lens, sources[i].point, centres[i], pixel_mm, size_px, rays, 2 + i));
    panels.back().label = sources[i].label;
  }
  return panels;
}

std::string render_bokeh_svg(const LensSystem& lens, const std::vector<PointSpread>& panels, const std::string& png_href) {
  LR_CHECK(!panels.empty());
  const int size = panels.front().size_px, gap = 8;
  const double margin = 30, top = 70;
  const double image_w = double(panels.size() * size_t(size) + (panels.size() - 1) * size_t(gap));
  const double width = std::max(2 * margin + image_w, 560.0), height = top + size + 90;
  const std::string title = "Bokeh of " + lens.prescription().name + ": a point at " +
                            format_number(panels.front().point_lens_mm.z / 1000.0, 3) + " m from the film";
  SvgWriter svg(width, height, title);
  svg.text({margin, 24}, title, "class=\"title\" font-size=\"16\" font-weight=\"bold\"");
  std::string iris = "circular stop";
  if (const Iris* i = lens.iris())
    iris = i->shape().blades ? std::to_string(i->shape().blades) + " blades at " + format_number(i->shape().rotation_deg, 1) +
                                   " deg, curvature " + format_number(i->shape().curvature, 2)
                             : "circular stop";
  if (lens.iris() && lens.iris()->mask()) iris += ", mask " + lens.iris()->mask()->name();
  svg.text({margin, 44},
           "film " + format_number(lens.film_distance_mm(), 3) + " mm, stop " + format_number(lens.stop_diameter_mm(), 3) +
               " mm (" + iris + "); traced from the point to the film, shown as in the picture",
           "font-size=\"12\" fill=\"#444444\"");
  svg.image({margin, top}, {image_w, double(size)}, png_href, "class=\"psf\"");
  for (size_t i = 0; i < panels.size(); ++i) {
    const double x = margin + double(i * size_t(size + gap));
    svg.rect({x, top}, {double(size), double(size)}, "fill=\"none\" stroke=\"#888888\" stroke-width=\"0.5\"");
    svg.text({x, top + size + 16}, panels[i].label, "font-size=\"12\"");
    svg.text({x, top + size + 30},
             "film (" + format_number(panels[i].centre_film_mm.x, 2) + ", " + format_number(panels[i].centre_film_mm.y, 2) +
                 ") mm; " + format_number(100 * panels[i].passed_fraction, 1) + "% of rays pass",
             "font-size=\"11\" fill=\"#444444\"");
  }
  // Scale bar: a round length near a quarter of a panel.
  const double panel_mm = size * panels.front().pixel_mm;
  double bar_mm = std::pow(10.0, std::floor(std::log10(0.25 * panel_mm)));
  if (5 * bar_mm <= 0.3 * panel_mm) bar_mm *= 5;
  else if (2 * bar_mm <= 0.3 * panel_mm) bar_mm *= 2;
  const Vec2d bar{margin, top + size + 52};
  svg.line(bar, bar + Vec2d{bar_mm / panels.front().pixel_mm, 0}, "class=\"scale-bar\" stroke=\"#000000\" stroke-width=\"2\"");
  svg.text(bar + Vec2d{bar_mm / panels.front().pixel_mm + 6, 4}, format_number(bar_mm, 3) + " mm on the film",
           "font-size=\"12\"");
  return svg.finish();
}

std::string render_bokeh_csv(const std::vector<PointSpread>& panels) {
  std::string csv = "panel,film_x_mm,film_y_mm,value\n";
  char line[160];
  for (size_t i = 0; i < panels.size(); ++i) {
    const PointSpread& p = panels[i];
    for (int row = 0; row < p.size_px; ++row)
      for (int col = 0; col < p.size_px; ++col) {
        const double v = p.values[size_t(row) * size_t(p.size_px) + size_t(col)];
        if (v == 0) continue;
        const double x = p.centre_film_mm.x - (col + 0.5 - 0.5 * p.size_px) * p.pixel_mm;
        const double y = p.centre_film_mm.y + (row + 0.5 - 0.5 * p.size_px) * p.pixel_mm;
        std::snprintf(line, sizeof line, "%zu,%.9g,%.9g,%.9g\n", i, x, y, v);
        csv += line;
      }
  }
  return csv;
}

}  // namespace lr
