// The lens's own defocus (issue 24, the `coc` AOV): the diameter on the film of the blur
// spot of a scene point, found with real rays through the lens at its film distance, stop
// and iris, not with the thin-lens formula.
//
// A bundle of rays leaves the point toward a fixed set of points on the front plane (kRays
// points of Vogel's sunflower spiral over the entrance-pupil bounds' disk for that point:
// pupils/entrance_pupil.h, then kRays more over the disk the passing ones span, widened by
// two point spacings); each is traced scene -> film (LensSystem::trace_from_scene at the d
// line) and lands on the film plane or dies. The spiral is uniform in area over the disk
// without a grid's rows and rings (whose alignment with the pupil's edge moved the estimate
// by several percent), so the survivors are uniform over the entrance pupil,
// and where a defocused point's spot is the pupil's image (paraxially, an affine map) they
// land uniformly over the spot. The diameter reported is that of the uniform disc with the
// landings' second moment about their centroid: D = 2 sqrt(2 (var x + var y)) (a uniform
// disc of radius R has var x + var y = R^2 / 2). For an aberrated or vignetted (cat's-eye)
// spot it is the equivalent disc's diameter; for a point in focus it is the residual
// aberration's (about the RMS spot diameter times sqrt 2).
#pragma once
#include <memory>
#include <optional>

#include "camera/camera.h"
#include "core/transform.h"
#include "pupils/entrance_pupil.h"

namespace lr {

class DefocusSpot {
 public:
  static constexpr int kRays = 256;  // rays per point and stage
  // Builds the entrance-pupil bounds unless the camera has them (a fraction of a second).
  explicit DefocusSpot(const RealisticCamera& camera);
  // The spot diameter (mm on the film) of world point `point`; nullopt when fewer than 3
  // rays of the bundle reach the film plane (a point outside the lens's field or behind it).
  std::optional<double> diameter_mm(Vec3f point) const;

 private:
  const RealisticCamera& m_camera;
  Mat4 m_camera_from_world;
  double m_front_plane_z_mm = 0, m_front_z_min_mm = 0, m_front_radius_mm = 0;
  std::shared_ptr<const EntrancePupilBounds> m_entrance;
};

}  // namespace lr
