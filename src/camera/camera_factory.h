// Building cameras. The pinhole and thin-lens models are matched to a realistic camera so
// that comparisons show the lens's effects, not a different framing (issue 3,
// `--camera-model`): same position (the real lens's entrance pupil), same diagonal field
// of view, and for the thin lens the same plane of focus and entrance-pupil aperture.
#pragma once
#include <memory>

#include "camera/camera.h"
#include "core/transform.h"
#include "optics/lens_system.h"

namespace lr {

// world_from_film: the film centre's frame (camera space: looking down -Z, +Y up, metres).
// LensSampling::ExitPupil builds the lens's exit-pupil tables for the film diagonal. The
// camera is spectral when the lens disperses (LensSystem::is_dispersive).
RealisticCamera make_realistic_camera(const Mat4& world_from_film, std::shared_ptr<const LensSystem> lens,
                                      const FilmGeometry& film, LensSampling sampling = LensSampling::RearElement);

// Where a matched pinhole / thin lens goes and what it sees, derived from the real lens.
struct MatchedProjection {
  double pupil_z_mm = 0;    // entrance pupil on the axis, lens frame (film at 0, +z toward the scene)
  double tan_half_diagonal = 0;
  bool from_real_chief_ray = false;  // false: paraxial estimate (no chief ray reaches the film corner)
};
// Diagonal field from the real chief ray (through the stop centre) that reaches the film
// corner when one exists and leaves at less than 85 degrees; otherwise the paraxial chief
// ray slope (pupil magnification / exit-pupil-to-film distance). Entrance pupil from the
// paraxial trace (compute_paraxial_properties).
MatchedProjection compute_matched_projection(const LensSystem& lens, const FilmGeometry& film);

PinholeCamera make_pinhole_matching(const RealisticCamera& realistic);
// Focal length = EFL (implied by the matched field), aperture = the entrance pupil, focus
// plane where the real lens focuses at its film distance (focus_distance_for_film).
ThinLensCamera make_thin_lens_matching(const RealisticCamera& realistic);

}  // namespace lr
