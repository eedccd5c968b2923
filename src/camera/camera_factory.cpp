#include "camera/camera_factory.h"

#include <cmath>
#include <numbers>

#include "core/error.h"
#include "optics/lens_analysis.h"
#include "pupils/exit_pupil.h"

namespace lr {

namespace {

constexpr double m_per_mm = 1e-3;

// The real chief ray for film height h (through the centre of the stop), leaving the front
// element; nullopt when it does not get through the lens.
std::optional<LensRay> trace_chief_ray(const LensSystem& lens, double h) {
  const auto x = find_chief_ray_rear_x_mm(lens, h);
  if (!x) return std::nullopt;
  const Vec3d origin{h, 0, 0};
  LensRay out;
  if (!lens.trace_from_film({origin, normalize(Vec3d{*x, 0, lens.rear_z_mm()} - origin)}, &out).passed())
    return std::nullopt;
  return out;
}

}  // namespace

RealisticCamera make_realistic_camera(const Mat4& world_from_film, std::shared_ptr<const LensSystem> lens,
                                      const FilmGeometry& film, LensSampling sampling) {
  LR_CHECK(lens != nullptr && film.width_px > 0 && film.height_px > 0);
  check_rear_rim_clears_film(*lens);
  RealisticCamera camera{world_from_film, std::move(lens), film, sampling, nullptr, {}, false, nullptr};
  camera.spectral = camera.lens->is_dispersive();
  // The tables bound the sequential rays (ghosts are sampled beside them: camera.cpp).
  const LensSystem sequential = camera.lens->sequential();
  if (sampling == LensSampling::ExitPupil && camera.lens->is_dispersive()) {
    for (int band = 0; band < kPupilWavelengthBands; ++band)
      camera.pupil_bands.push_back(
          std::make_shared<const ExitPupilSampler>(sequential, 0.5 * film.diagonal_mm, pupil_band_options(band)));
  } else if (sampling == LensSampling::ExitPupil) {
    camera.pupil = std::make_shared<const ExitPupilSampler>(sequential, 0.5 * film.diagonal_mm);
  }
  return camera;
}

MatchedProjection compute_matched_projection(const LensSystem& lens, const FilmGeometry& film) {
  const double half_diag_mm = 0.5 * film.diagonal_mm;
  // A near-axis chief ray gives the paraxial field scale (tan(theta) per mm of film height)
  // and, where it crosses the axis in object space, the entrance pupil.
  const double h_small = 1e-3 * half_diag_mm;
  const auto small = trace_chief_ray(lens, h_small);
  if (!small || small->direction.x == 0)
    throw InputError({lens.prescription().path, 0, 0},
                     "no chief ray near the centre of the film passes the lens, so no pinhole or thin-lens camera "
                     "matches it (use --camera-model realistic)");
  const Vec3d o = small->origin, d = small->direction;
  MatchedProjection result;
  result.pupil_z_mm = o.z - o.x * d.z / d.x;
  // The film point at +h images the scene at -x: the object-side slope has the opposite sign.
  const double paraxial_tan_per_mm = -(d.x / d.z) / h_small;
  result.tan_half_diagonal = paraxial_tan_per_mm * half_diag_mm;
  if (const auto corner = trace_chief_ray(lens, half_diag_mm)) {
    const double tan_corner = -corner->direction.x / corner->direction.z;
    const double max_tan = std::tan(85.0 * std::numbers::pi / 180.0);
    if (corner->direction.z > 0 && tan_corner > 0 && tan_corner < max_tan) {
      result.tan_half_diagonal = tan_corner;
      result.from_real_chief_ray = true;
    }
  }
  return result;
}

PinholeCamera make_pinhole_matching(const RealisticCamera& realistic) {
  const MatchedProjection p = compute_matched_projection(*realistic.lens, realistic.film);
  const FilmGeometry& film = realistic.film;
  PinholeCamera camera;
  // Camera space looks down -Z, so the pupil (toward the scene) is at -Z.
  camera.world_from_camera = realistic.world_from_camera * Mat4::translate({0, 0, -p.pupil_z_mm * m_per_mm});
  camera.tan_half_width = p.tan_half_diagonal * film.width_mm() / film.diagonal_mm;
  camera.tan_half_height = p.tan_half_diagonal * film.height_mm() / film.diagonal_mm;
  camera.film = film;
  return camera;
}

ThinLensCamera make_thin_lens_matching(const RealisticCamera& realistic) {
  const LensSystem& lens = *realistic.lens;
  const PinholeCamera pinhole = make_pinhole_matching(realistic);
  const MatchedProjection p = compute_matched_projection(lens, realistic.film);
  const ParaxialProperties para = compute_paraxial_properties(lens);
  ThinLensCamera camera;
  camera.world_from_camera = pinhole.world_from_camera;
  camera.tan_half_width = pinhole.tan_half_width;
  camera.tan_half_height = pinhole.tan_half_height;
  camera.aperture_radius_m = 0.5 * para.entrance_pupil_diameter_mm * m_per_mm;
  // focus_distance_for_film measures from the film plane; the thin lens sits at the pupil.
  camera.focus_distance_m = focus_distance_for_film(lens, lens.film_distance_mm()) - p.pupil_z_mm * m_per_mm;
  camera.film = realistic.film;
  return camera;
}

}  // namespace lr
