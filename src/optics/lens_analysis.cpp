// First-order optics of a LensSystem.
//
// Paraxial properties come from 2x2 ray-transfer matrices acting on (y, n u) (Smith,
// Modern Optical Engineering, ch. 3; Hecht, Optics §6.2): refraction [[1, 0], [-phi, 1]]
// with phi = (n' - n) / R in the file's sign convention (R > 0: centre toward the film,
// i.e. downstream for light from the scene), transfer over t in index n' [[1, t/n'], [0, 1]].
// Both have determinant 1, so for a system matrix [[A, B], [C, D]] from the front vertex
// to the rear vertex, in air on both sides: EFL = -1/C, BFD = -A/C, FFD = -D/C.
// Focusing uses real rays instead (pbrt-v4's thick-lens approximation): the same numbers
// to within the near-axis ray's height squared, and it sees exactly the traced geometry.
#include "optics/lens_analysis.h"

#include <cmath>
#include <limits>
#include <sstream>

#include "core/error.h"

namespace lr {
namespace {

struct Matrix2 {
  double a = 1, b = 0, c = 0, d = 1;
};
// this = m * this (m applied after).
Matrix2 then(const Matrix2& first, const Matrix2& m) {
  return {m.a * first.a + m.b * first.c, m.a * first.b + m.b * first.d, m.c * first.a + m.d * first.c,
          m.c * first.b + m.d * first.d};
}
Matrix2 refraction(const LensSystem::Surface& s) {
  const double power = s.radius_mm == 0 ? 0.0 : (s.ior_behind - s.ior_in_front) / s.radius_mm;
  return {1, 0, -power, 1};
}
Matrix2 transfer(double thickness_mm, double ior) { return {1, thickness_mm / ior, 0, 1}; }

double thickness_after(const LensSystem& lens, size_t i) {
  const auto s = lens.surfaces();
  return i + 1 < s.size() ? s[i].vertex_z_mm - s[i + 1].vertex_z_mm : 0.0;
}

// Front vertex -> just in front of surface `end` (its vertex plane, before it refracts).
Matrix2 matrix_to_surface(const LensSystem& lens, size_t end) {
  Matrix2 m;
  const auto s = lens.surfaces();
  for (size_t i = 0; i < end; ++i) {
    m = then(m, refraction(s[i]));
    m = then(m, transfer(thickness_after(lens, i), s[i].ior_behind));
  }
  return m;
}
// Vertex plane of surface `begin` (before it refracts) -> just behind the rear vertex.
Matrix2 matrix_from_surface(const LensSystem& lens, size_t begin) {
  Matrix2 m;
  const auto s = lens.surfaces();
  for (size_t i = begin; i < s.size(); ++i) {
    m = then(m, refraction(s[i]));
    if (i + 1 < s.size()) m = then(m, transfer(thickness_after(lens, i), s[i].ior_behind));
  }
  return m;
}

std::string format_number(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

// Thick-lens model measured with near-axis real rays, offsets from the rear vertex
// (positive toward the scene, the frame's +z).
struct ThickLens {
  double efl_mm;
  double front_principal_offset_mm;  // z_H - rear vertex z
  double rear_principal_offset_mm;   // z_H' - rear vertex z
};

// A near-axis ray that does not get through is a property of the lens file (a surface that
// blocks the axis, caps touching at the vertex, a rim past the film), not a bug.
void require_passed(const LensSystem& lens, const TraceOutcome& r, double h_mm, const char* from) {
  if (r.passed()) return;
  const LensPrescription& rx = lens.prescription();
  throw InputError({rx.path, 0, 0}, "a ray " + format_number(h_mm) + " mm from the axis, parallel to it from the " +
                                        from + ", does not pass the lens: " + to_string(r.fate) + " at surface " +
                                        std::to_string(r.surface) + " (line " +
                                        std::to_string(rx.surfaces[size_t(r.surface)].source_line) +
                                        "); the thick-lens model needs rays near the axis");
}

ThickLens measure_thick_lens(const LensSystem& lens) {
  const auto s = lens.surfaces();
  const double h = 1e-3 * std::min({s.front().aperture_radius_mm, s.back().aperture_radius_mm,
                                    s[lens.stop_index()].aperture_radius_mm});
  const std::string& path = lens.prescription().path;
  // From the scene, parallel to the axis: crosses the axis at F', meets the incoming
  // line's height at the rear principal plane H'.
  LensRay out;
  TraceOutcome r = lens.trace_from_scene({{h, 0, lens.front_z_mm() + 1}, {0, 0, -1}}, &out);
  require_passed(lens, r, h, "scene");
  if (out.direction.x == 0) throw InputError({path, 0, 0}, "the lens is afocal (no focal length)");
  const double z_rear_principal = out.origin.z + (h - out.origin.x) / out.direction.x * out.direction.z;
  const double z_rear_focus = out.origin.z - out.origin.x / out.direction.x * out.direction.z;
  // From the film side, parallel to the axis: the front principal plane H.
  r = lens.trace_from_film({{h, 0, 0}, {0, 0, 1}}, &out);
  require_passed(lens, r, h, "film");
  if (out.direction.x == 0) throw InputError({path, 0, 0}, "the lens is afocal (no focal length)");
  const double z_front_principal = out.origin.z + (h - out.origin.x) / out.direction.x * out.direction.z;
  const double rear = lens.rear_z_mm();
  const ThickLens t{z_rear_principal - z_rear_focus, z_front_principal - rear, z_rear_principal - rear};
  if (!std::isfinite(t.efl_mm) || !std::isfinite(t.front_principal_offset_mm) || !std::isfinite(t.rear_principal_offset_mm))
    throw InputError({path, 0, 0}, "the near-axis rays give no finite focal length (EFL " + format_number(t.efl_mm) + " mm)");
  return t;
}

// Focusing needs a converging lens: a diverging one forms only virtual images.
void require_real_image(const LensSystem& lens, const ThickLens& t) {
  if (t.efl_mm <= 0)
    throw InputError({lens.prescription().path, 0, 0},
                     "the lens forms no real image (EFL " + format_number(t.efl_mm) + " mm)");
}

}  // namespace

ParaxialProperties compute_paraxial_properties(const LensSystem& lens) {
  const auto s = lens.surfaces();
  const size_t stop = size_t(lens.stop_index());
  const Matrix2 system = matrix_from_surface(lens, 0);
  ParaxialProperties p;
  if (system.c == 0) throw InputError({lens.prescription().path, 0, 0}, "the lens is afocal (no focal length)");
  p.efl_mm = -1.0 / system.c;
  p.bfd_mm = -system.a / system.c;
  p.ffd_mm = -system.d / system.c;
  p.front_principal_plane_mm = p.efl_mm - p.ffd_mm;
  p.rear_principal_plane_mm = p.bfd_mm - p.efl_mm;
  p.total_track_mm = lens.total_track_mm();

  // Entrance pupil: the stop imaged into object space. A ray crossing the axis at z_e
  // behind the front vertex reaches the stop at A(-z_e u) + B u = 0, so z_e = B/A, and a
  // beam of height h from infinity has height A h at the stop.
  const Matrix2 front = matrix_to_surface(lens, stop);
  p.entrance_pupil_position_mm = front.b / front.a;
  p.entrance_pupil_diameter_mm = lens.stop_diameter_mm() / std::abs(front.a);
  // Exit pupil: the stop imaged into the film space; a ray leaving the stop's centre reaches
  // the rear vertex at (B nu, D nu), crossing the axis -B/D behind it; magnification 1/D.
  const Matrix2 rear = matrix_from_surface(lens, stop);
  p.exit_pupil_position_mm = -rear.b / rear.d;
  p.exit_pupil_diameter_mm = lens.stop_diameter_mm() / std::abs(rear.d);
  p.f_number = p.efl_mm / p.entrance_pupil_diameter_mm;
  p.f_number_open = p.efl_mm / (lens.max_stop_diameter_mm() / std::abs(front.a));

  // The surface that clips an axial beam from infinity first: smallest aperture / |y|.
  double y = 1, nu = 0, best = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < s.size(); ++i) {
    if (std::abs(y) > 0 && s[i].aperture_radius_mm / std::abs(y) < best) {
      best = s[i].aperture_radius_mm / std::abs(y);
      p.limiting_surface = int(i);
    }
    const Matrix2 m = refraction(s[i]);
    nu = m.c * y + nu;
    y += thickness_after(lens, i) * nu / s[i].ior_behind;
  }
  return p;
}

double film_distance_for_focus(const LensSystem& lens, double focus_distance_m) {
  if (!(focus_distance_m > 0))
    throw InputError::for_option("--focus", "the focus distance must be a positive number of metres (or inf), found " +
                                                format_number(focus_distance_m));
  const ThickLens t = measure_thick_lens(lens);
  require_real_image(lens, t);
  // Gauss: 1/s + 1/s' = 1/f with s = D - z_H and s' = z_H' (film at z = 0). With the film
  // distance F, z_H = F + a and z_H' = F + b, so s' = x = F + b and s = L - x with
  // L = D - a + b; then x^2 - L x + L f = 0. The smaller root is the image behind the lens
  // (it tends to f as D grows); it exists for L >= 4 f. Written as
  // x = 2 f / (1 + sqrt(1 - 4 f / L)) (the product of the roots is L f), it has no
  // cancellation for distant objects (the textbook form loses 0.02 mm at 1e12 m) and
  // gives x = f at infinity.
  const double f = t.efl_mm;
  const double l = focus_distance_m * 1000.0 - t.front_principal_offset_mm + t.rear_principal_offset_mm;
  const double q = l > 0 ? 1.0 - 4.0 * f / l : -1.0;
  const double film_mm = q < 0 ? -1.0 : 2.0 * f / (1.0 + std::sqrt(q)) - t.rear_principal_offset_mm;
  if (!(film_mm > 0)) {
    const double closest_m = (4.0 * f + t.front_principal_offset_mm - t.rear_principal_offset_mm) / 1000.0;
    throw InputError::for_option("--focus", format_number(focus_distance_m) + " m is closer than " +
                                                lens.prescription().name + " can focus (about " +
                                                format_number(closest_m) + " m from the film)");
  }
  return film_mm;
}

double infinity_focus_film_distance(const LensSystem& lens) {
  const ThickLens t = measure_thick_lens(lens);
  return t.efl_mm - t.rear_principal_offset_mm;  // s' = f
}

double focus_distance_for_film(const LensSystem& lens, double film_distance_mm) {
  const ThickLens t = measure_thick_lens(lens);
  require_real_image(lens, t);
  const double f = t.efl_mm;
  // Newton's form: with the image x' = s' - f behind the rear focal point, the object lies
  // f^2 / x' in front of the front focal point (x x' = f^2); x' is taken from the film's
  // distance to F' directly, so distant objects keep their precision.
  const double behind_focus_mm = film_distance_mm - (f - t.rear_principal_offset_mm);  // x'
  if (!(behind_focus_mm > 0)) return std::numeric_limits<double>::infinity();
  const double object_mm = f + f * f / behind_focus_mm;  // s, from H
  return (object_mm + film_distance_mm + t.front_principal_offset_mm) / 1000.0;
}

double best_focus_film_distance(const LensSystem& lens, double focus_distance_m) {
  const double start_mm = film_distance_for_focus(lens, focus_distance_m);
  LensSystem probe = lens;
  const ParaxialProperties para = compute_paraxial_properties(lens);
  const double object_z_mm = focus_distance_m * 1000.0;
  // A meridional fan toward the entrance pupil, over-filled so that the real stop and rims
  // (not the paraxial pupil) decide which rays pass. By rotational symmetry each ray stands
  // for a ring of pupil area ~ r dr: RMS^2 = sum r_i x_i^2 / sum r_i.
  constexpr int fan_rays = 256;
  const double fan_radius_mm = 0.65 * para.entrance_pupil_diameter_mm;
  auto rms_spot = [&](double film_mm) {
    probe.set_film_distance_mm(film_mm);
    const Vec3d object{0, 0, object_z_mm};
    const double pupil_z = probe.front_z_mm() - para.entrance_pupil_position_mm;
    double sum_w = 0, sum_wx2 = 0;
    for (int i = 0; i < fan_rays; ++i) {
      const double r = (i + 0.5) / fan_rays * fan_radius_mm;
      // An object at infinity sends rays parallel to the axis.
      const LensRay in = std::isfinite(object_z_mm)
                             ? LensRay{object, normalize(Vec3d{r, 0, pupil_z} - object)}
                             : LensRay{{r, 0, probe.front_z_mm() + 1.0}, {0, 0, -1}};
      LensRay out;
      if (!probe.trace_from_scene(in, &out).passed()) continue;
      const double x = out.origin.x - out.origin.z * out.direction.x / out.direction.z;
      sum_w += r;
      sum_wx2 += r * x * x;
    }
    return sum_w > 0 ? std::sqrt(sum_wx2 / sum_w) : std::numeric_limits<double>::infinity();
  };
  // Coarse scan of +-5% of the focal length around the thick-lens focus, then golden section.
  const double half_range = 0.05 * para.efl_mm;
  constexpr int scan_steps = 40;
  const double step = 2 * half_range / scan_steps;
  double best_mm = start_mm, best_rms = rms_spot(start_mm);
  for (int k = 0; k <= scan_steps; ++k) {
    const double film = start_mm - half_range + k * step;
    if (film <= 0) continue;
    const double v = rms_spot(film);
    if (v < best_rms) {
      best_rms = v;
      best_mm = film;
    }
  }
  double lo = std::max(best_mm - step, 1e-6), hi = best_mm + step;
  const double inv_phi = (std::sqrt(5.0) - 1) / 2;
  double x1 = hi - inv_phi * (hi - lo), x2 = lo + inv_phi * (hi - lo);
  double f1 = rms_spot(x1), f2 = rms_spot(x2);
  // To 1e-6 mm, or to the film distance's own resolution for a lens focusing kilometres
  // behind its rear vertex; a cap on the iterations besides (bounded work whatever the lens).
  for (int iteration = 0; iteration < 200 && hi - lo > 1e-6 * std::max(1.0, std::abs(hi)); ++iteration) {
    if (f1 < f2) {
      hi = x2;
      x2 = x1;
      f2 = f1;
      x1 = hi - inv_phi * (hi - lo);
      f1 = rms_spot(x1);
    } else {
      lo = x1;
      x1 = x2;
      f1 = f2;
      x2 = lo + inv_phi * (hi - lo);
      f2 = rms_spot(x2);
    }
  }
  return 0.5 * (lo + hi);
}

double stop_diameter_for_f_number(const LensSystem& lens, double f_number) {
  if (!(f_number > 0) || !std::isfinite(f_number))
    throw InputError::for_option("--fstop", "the f-number must be positive, found " + format_number(f_number));
  const ParaxialProperties p = compute_paraxial_properties(lens);
  // The entrance pupil scales with the stop: EP = stop / |A|.
  const double diameter = lens.stop_diameter_mm() * p.efl_mm / (f_number * p.entrance_pupil_diameter_mm);
  if (diameter > lens.max_stop_diameter_mm() * (1 + 1e-12))
    throw InputError::for_option("--fstop", "f/" + format_number(f_number) + " needs a stop of " + format_number(diameter) +
                                                " mm; " + lens.prescription().name + " opens to " +
                                                format_number(lens.max_stop_diameter_mm()) + " mm (f/" +
                                                format_number(p.f_number_open) + ")");
  return std::min(diameter, lens.max_stop_diameter_mm());
}

}  // namespace lr
