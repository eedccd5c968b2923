#include "lens_tools/chromatic.h"

#include <cmath>
#include <limits>

#include "pupils/exit_pupil.h"

namespace lr {
namespace {

// The real chief ray (through the stop centre) from film point (h, 0, 0), leaving the front element.
std::optional<LensRay> chief_ray_from_film(const LensSystem& lens, double h) {
  const auto x = find_chief_ray_rear_x_mm(lens, h);
  if (!x) return std::nullopt;
  const Vec3d origin{h, 0, 0};
  LensRay out;
  if (!lens.trace_from_film({origin, normalize(Vec3d{*x, 0, lens.rear_z_mm()} - origin)}, &out).passed())
    return std::nullopt;
  return out;
}

// Where a ray leaving the lens goes in object space: its height on the object plane
// (object_z_mm from the film), or its slope for an object at infinity.
double object_coordinate(const LensRay& r, double object_z_mm) {
  if (!std::isfinite(object_z_mm)) return r.direction.x / r.direction.z;
  return r.origin.x + (object_z_mm - r.origin.z) * r.direction.x / r.direction.z;
}

}  // namespace

double paraxial_film_distance_for_focus(const ParaxialProperties& p, double focus_distance_m) {
  if (!std::isfinite(focus_distance_m)) return p.bfd_mm;
  // Gauss 1/s + 1/s' = 1/f with s, s' from the principal planes: as film_distance_for_focus,
  // with z_H - rear vertex = track - H and z_H' - rear vertex = -H'.
  const double a = p.total_track_mm - p.front_principal_plane_mm;
  const double b = -p.rear_principal_plane_mm;
  const double l = focus_distance_m * 1000.0 - a + b;  // s + s'
  // s' = (l - sqrt(l^2 - 4 l f)) / 2 = 2 f / (1 + sqrt(1 - 4 f / l)): the second form has no
  // cancellation for distant objects (as film_distance_for_focus).
  const double q = 1.0 - 4.0 * p.efl_mm / l;
  return q < 0 || p.efl_mm <= 0 ? std::numeric_limits<double>::quiet_NaN() : 2.0 * p.efl_mm / (1.0 + std::sqrt(q)) - b;
}

double paraxial_film_distance_at(const LensSystem& lens, double wavelength_nm, double focus_distance_m) {
  return paraxial_film_distance_for_focus(compute_paraxial_properties(lens.at_wavelength(wavelength_nm)), focus_distance_m);
}

double best_focus_film_distance_at(const LensSystem& lens, double wavelength_nm, double focus_distance_m) {
  const LensSystem at = lens.at_wavelength(wavelength_nm);
  const ParaxialProperties para = compute_paraxial_properties(at);
  // A meridional fan from the object toward the paraxial entrance pupil, over-filled so that
  // the real stop and rims decide which rays pass; each ray starts 1 mm in front of the
  // front vertex (rays from a distant object point would lose their digits in the sphere
  // intersection). By rotational symmetry a ray at pupil radius r stands for a ring of area
  // ~ r dr. Leaving the lens, ray i crosses the plane at height z (lens frame) at
  // x_i(z) = a_i + b_i z, so the weighted mean square spot sum r_i x_i(z)^2 is a quadratic in
  // z with its minimum at z* = -sum r a b / sum r b^2: the best focus in closed form.
  constexpr int kFanRays = 256;
  const double fan_radius_mm = 0.65 * para.entrance_pupil_diameter_mm;
  const double pupil_z = at.front_z_mm() - para.entrance_pupil_position_mm;
  const double start_z = at.front_z_mm() + 1.0;
  const Vec3d object{0, 0, focus_distance_m * 1000.0};
  double sum_rab = 0, sum_rbb = 0;
  for (int i = 0; i < kFanRays; ++i) {
    const double r = (i + 0.5) / kFanRays * fan_radius_mm;
    const Vec3d pupil{r, 0, pupil_z};
    const Vec3d d = std::isfinite(focus_distance_m) ? normalize(pupil - object) : Vec3d{0, 0, -1};
    const Vec3d origin = pupil + d * ((start_z - pupil_z) / d.z);
    LensRay out;
    if (!at.trace_from_scene({origin, d}, &out).passed() || out.direction.z == 0) continue;
    const double b = out.direction.x / out.direction.z;
    const double a = out.origin.x - out.origin.z * b;
    sum_rab += r * a * b;
    sum_rbb += r * b * b;
  }
  if (!(sum_rbb > 0)) return std::numeric_limits<double>::quiet_NaN();
  // The film moves to z*: the rear vertex to film distance shrinks by z*.
  return at.film_distance_mm() + sum_rab / sum_rbb;
}

AxialColor compute_axial_color(const LensSystem& lens, double focus_distance_m) {
  if (!lens.is_dispersive()) return {};
  return {paraxial_film_distance_at(lens, kWavelengthF_nm, focus_distance_m) -
              paraxial_film_distance_at(lens, kWavelengthC_nm, focus_distance_m),
          best_focus_film_distance_at(lens, kWavelengthF_nm, focus_distance_m) -
              best_focus_film_distance_at(lens, kWavelengthC_nm, focus_distance_m)};
}

std::optional<double> chief_ray_film_height_mm(const LensSystem& lens, double film_radius_mm, double wavelength_nm,
                                               double focus_distance_m) {
  const double object_z_mm = std::isfinite(focus_distance_m) ? focus_distance_m * 1000.0 : INFINITY;
  const auto reference = chief_ray_from_film(lens.at_wavelength(kWavelengthD_nm), film_radius_mm);
  if (!reference) return std::nullopt;
  const double target = object_coordinate(*reference, object_z_mm);
  if (!lens.is_dispersive()) return film_radius_mm;
  const LensSystem at = lens.at_wavelength(wavelength_nm);
  auto miss = [&](double h) -> std::optional<double> {
    const auto ray = chief_ray_from_film(at, h);
    if (!ray) return std::nullopt;
    return object_coordinate(*ray, object_z_mm) - target;
  };
  // Secant iteration from the d-line height: the object coordinate is smooth and nearly
  // linear in the film height, and the colour shifts it by a small fraction.
  double h0 = film_radius_mm, h1 = film_radius_mm + 1e-3 * std::max(1.0, std::abs(film_radius_mm));
  std::optional<double> g0 = miss(h0), g1 = miss(h1);
  for (int it = 0; it < 40 && g0 && g1; ++it) {
    if (*g1 == *g0) break;
    const double h2 = h1 - *g1 * (h1 - h0) / (*g1 - *g0);
    h0 = h1, g0 = g1;
    h1 = h2, g1 = miss(h1);
    if (std::abs(h1 - h0) < 1e-11 * std::max(1.0, std::abs(h1))) break;
  }
  if (!g1) return std::nullopt;
  return h1;
}

std::vector<LateralColor> compute_lateral_color(const LensSystem& lens, double film_half_diagonal_mm,
                                                std::span<const double> field_fractions, double focus_distance_m) {
  std::vector<LateralColor> out;
  for (double f : field_fractions) {
    LateralColor c{f, f * film_half_diagonal_mm, std::nullopt};
    const auto hf = chief_ray_film_height_mm(lens, c.film_radius_mm, kWavelengthF_nm, focus_distance_m);
    const auto hc = chief_ray_film_height_mm(lens, c.film_radius_mm, kWavelengthC_nm, focus_distance_m);
    if (hf && hc) c.f_minus_c_mm = *hf - *hc;
    out.push_back(c);
  }
  return out;
}

Chart make_chromatic_chart(const LensSystem& lens) {
  Chart chart;
  chart.title = "Chromatic focal shift, " + lens.prescription().name;
  chart.x_label = "wavelength (nm)";
  chart.y_label = "film distance of focus minus at the d line (mm)";
  chart.csv_header = {"wavelength_nm", "paraxial_film_mm", "paraxial_shift_mm", "best_focus_film_mm", "best_focus_shift_mm"};
  if (!lens.is_dispersive()) return chart;
  const double focus_m = focus_distance_for_film(lens.at_wavelength(kWavelengthD_nm), lens.film_distance_mm());
  const double paraxial_d = paraxial_film_distance_at(lens, kWavelengthD_nm, focus_m);
  const double best_d = best_focus_film_distance_at(lens, kWavelengthD_nm, focus_m);
  ChartSeries paraxial{"paraxial", {}, {}, true};
  ChartSeries best{"best focus, real rays at the stop", {}, {}, false};
  for (int nm = 400; nm <= 700; nm += 10) {
    const double pf = paraxial_film_distance_at(lens, nm, focus_m);
    const double bf = best_focus_film_distance_at(lens, nm, focus_m);
    paraxial.x.push_back(nm);
    paraxial.y.push_back(pf - paraxial_d);
    best.x.push_back(nm);
    best.y.push_back(bf - best_d);
    chart.csv_rows.push_back({double(nm), pf, pf - paraxial_d, bf, bf - best_d});
  }
  chart.series = {paraxial, best};
  return chart;
}

}  // namespace lr
