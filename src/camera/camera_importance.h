// Joining a scene point to the camera (issue 21, docs/light-transport.md): the camera's side
// of light tracing. generate_ray goes film -> scene; connect goes scene -> film and says
// which raster position the light lands on and with what weight, consistently with the
// film value the path tracer estimates (the same measurement, seen from the other end).
//
// The measurement of pixel j (its mean film value; box filter) is
//   I_j = (1 / A_pix) ∫_pix V(x) dA(x),
// V the realistic camera's film irradiance per unit radiance (Kolb et al. 1995 eq. 4), or
// the pinhole's and thin lens's radiance. A light-path vertex y with throughput beta (per
// unit area at y, as light tracing carries it) and BSDF value f toward the camera adds
//   beta f |n_g(y) . w| weight
// to the integral of V over the pixel the connection lands in, in units of V times pixel
// area; w is `direction`, and `weight` holds the rest (the 1 / r^2 of the edge included):
//  - realistic: the lens conserves etendue (cos θ cos θ' dA dA' / r^2 on the film side
//    equals cos θ_p dA_p dω_p at the front plane), so with the front-plane point p drawn
//    with density pdf_p (1/mm^2; uniform on the entrance-pupil bounds' disk for y),
//    weight = T cos θ_p / (pdf_p r^2 A_pix), T the iris mask's transmission and A_pix the
//    pixel's area in mm^2;
//  - pinhole: raster area per solid angle, weight = W H / (4 tan_w tan_h cos^3 θ r^2);
//  - thin lens: the same, with θ the angle of the ray through the sampled lens point (the
//    uniform lens density cancels against the measurement's 1 / A_lens).
#pragma once
#include <memory>
#include <optional>

#include "camera/camera.h"
#include "core/vec.h"
#include "pupils/entrance_pupil.h"

namespace lr {

struct CameraConnection {
  Vec2d raster;        // where the light lands, continuous pixel coordinates
  Vec3f camera_point;  // world, metres: the end of the shadow ray (pinhole, lens point or front-plane point)
  Vec3f direction;     // unit, world, from the scene point toward camera_point
  float distance = 0;  // metres, from the scene point to camera_point
  double weight = 0;   // as above; 0 never returned
};

class CameraImportance {
 public:
  // entrance_tables: for the realistic camera, use the entrance-pupil bounds
  // (pupils/entrance_pupil.h: the camera's, or built here in a fraction of a second) so that
  // many more joins pass a stopped-down lens; without them joins draw the whole enclosing
  // disk of the front plane (still unbiased).
  explicit CameraImportance(const Camera& camera, bool entrance_tables = true);
  // A connection from scene point `point` (world) for lens sample u; nullopt when the
  // point is behind the camera, the sampled ray dies in the lens or lands off the film.
  // wavelength_nm: the path's wavelength (a spectral realistic camera traces at it).
  std::optional<CameraConnection> connect(Vec3f point, Vec2d u, double wavelength_nm) const;
  // The entrance-pupil bounds in use (realistic camera with entrance_tables), else null.
  const std::shared_ptr<const EntrancePupilBounds>& entrance_bounds() const { return m_entrance; }

 private:
  std::optional<CameraConnection> connect_pinhole(const PinholeCamera& c, Vec3d p_camera) const;
  std::optional<CameraConnection> connect_thin_lens(const ThinLensCamera& c, Vec3d p_camera, Vec2d u) const;
  std::optional<CameraConnection> connect_realistic(const RealisticCamera& c, Vec3d p_camera, Vec2d u,
                                                    double wavelength_nm) const;
  struct FrontPlanePoint {
    Vec2d point_mm;
    double pdf_per_mm2;
  };
  std::optional<FrontPlanePoint> sample_with_ghosts(Vec3d y_mm, double enclosing_radius_mm, Vec2d u) const;
  std::optional<CameraConnection> finish(const Mat4& world_from_camera, Vec3d p_camera, Vec3d q_camera, Vec2d raster,
                                         int width, int height, double weight) const;

  const Camera& m_camera;
  Mat4 m_camera_from_world;
  // Realistic camera: the front surface's cap lies within z in [m_front_z_min_mm,
  // m_front_plane_z_mm] (lens frame); joins draw points on the plane z = m_front_plane_z_mm.
  double m_front_plane_z_mm = 0, m_front_z_min_mm = 0, m_front_radius_mm = 0;
  double m_pixel_area_mm2 = 0;
  std::shared_ptr<const EntrancePupilBounds> m_entrance;
};

// Builds camera.entrance for the lens's current state (stop, iris, film distance).
void add_entrance_pupil_bounds(RealisticCamera& camera);

}  // namespace lr
