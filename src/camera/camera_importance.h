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
#include <array>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <vector>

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
  // The camera's own density of drawing this ray from camera_point (solid angle at
  // camera_point), per unit of the density connect drew camera_point with: see
  // pdf_direction. 0 when the camera's sampling never draws it.
  double pdf_direction = 0;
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
  // connect for many scene points at once: out[i] = connect(requests[i]...), or for a request
  // with its front-plane point given connect_through(...), but for rounding (the spans have
  // equal sizes). The realistic camera without lens reflections traces the joins' rays
  // kCameraRayBatch at a time through the lens (LensSystem::trace_from_scene_batch, structure
  // of arrays: several times cheaper per ray than the scalar trace); the other cameras, and a
  // reflecting lens, join point by point.
  struct JoinRequest {
    Vec3f point;    // world
    Vec2d u{0, 0};  // lens sample (connect)
    double wavelength_nm = kWavelengthD_nm;
    // connect_through: the front-plane point (world) and the density it was drawn with; 0:
    // connect's form.
    Vec3f front_point{0, 0, 0};
    double front_pdf_per_mm2 = 0;
  };
  void connect_batch(std::span<const JoinRequest> requests, std::span<std::optional<CameraConnection>> out) const;
  // Whether connect_along_every_ghost applies: a realistic camera whose lens reflects at most
  // twice (--lens-reflections 2: the sequential path and the ghosts).
  bool traces_every_ghost() const { return !m_ghost_paths.empty(); }
  // With traces_every_ghost: connect's front-plane point for `point` (lens sample u), and the
  // light through it along every path inside the lens, the sequential one and each ghost,
  // each with its exact weight (the reflectances and transmittances on the way) in place of
  // one path drawn by them: splitting at the lens, so that each join lands on every ghost.
  // Their pdf_direction: the camera's density over the front-plane density alone (no path
  // is drawn). *out gets those that land on the film. `segment_passes(direction, distance)`
  // (unit, from the point toward the front-plane point, and metres) is asked first, once:
  // whether light leaves along that segment at all (emission, visibility), so that a
  // segment that carries nothing costs no lens traces.
  void connect_along_every_ghost(Vec3f point, Vec2d u, double wavelength_nm,
                                 const std::function<bool(Vec3f direction, float distance)>& segment_passes,
                                 std::vector<CameraConnection>* out) const;
  // Bidirectional path tracing's weights (render/bdpt.h) compare the camera's two ways of
  // making one path: generate_ray (a film point uniform over the whole film, density 1/A_film,
  // and a rear-plane point by the camera's LensSampling) and connect (a front-plane point
  // drawn for the scene point). Only their ratio matters, so the camera vertex's density is
  // taken as connect's and the direction carries the rest:
  //   pdf_direction = p_camera(ray) cos θ_p / pdf_connect(camera_point),
  // p_camera the camera's density per unit etendue. The lens conserves etendue, so at the
  // film side it is p_film p_rear d^2 / cos^4 θ (Kolb et al. 1995: dA_film dA_rear cos^4 θ /
  // d^2, the rear-vertex plane parallel to the film at distance d). Pinhole and thin lens:
  // the raster density over the solid angle, 1 / (4 tan_w tan_h cos^3 θ) (their lens point
  // is drawn alike both ways). Returns infinity where connect never draws camera_point for
  // scene_point (the camera-only strategies then count alone), 0 where generate_ray never
  // draws the ray.
  double pdf_direction(Vec3f camera_point, Vec3f scene_point, double wavelength_nm) const;
  // pdf_direction for the ray the camera made from `sample` (`ray`, camera_point on it).
  // Without lens reflections the realistic camera's density per unit étendue comes with the
  // ray (CameraRay::pdf_per_etendue), so only connect's density is found here. With lens
  // reflections a ray's densities depend on its path inside the lens (LensPath): the camera's
  // is p_film p_rear P_film d^2 / cos^4 θ, P_film the probability of the reflect-or-refract
  // choices that made the path (étendue is conserved through reflections as through
  // refractions), and connect's is its front-plane density times P_scene, the probability
  // of the same path traced from the scene end; the weights compare strategies on the path
  // with its lens path (docs/lens-flare.md). Without reflections: pdf_direction.
  // pdf_against_every_ghost_join, when given, gets the same against connect_along_every_ghost
  // (which draws no path: P_scene = 1); without it, or without reflections, it equals the result.
  double pdf_direction_of_sample(const CameraSample& sample, const CameraRay& ray, Vec3f camera_point,
                                 Vec3f scene_point, double wavelength_nm,
                                 double* pdf_against_every_ghost_join = nullptr) const;
  // The camera vertex of a camera ray in connect's terms (world): the pinhole, the thin
  // lens's point, or where the realistic camera's ray crosses the front plane.
  Vec3f camera_point(const CameraRay& ray) const;
  // The entrance-pupil bounds in use (realistic camera with entrance_tables), else null.
  const std::shared_ptr<const EntrancePupilBounds>& entrance_bounds() const { return m_entrance; }

  // ---- Joins through a specular chain (render/manifold.h, docs/light-transport.md) ----
  // The camera vertex a manifold join ends at, drawn before the chain is solved. Realistic
  // camera (without lens reflections: nullopt and 0 with them): a point of the front plane,
  // drawn for a stand-in `bounds_point` (the chain's seed), as the join does not know the
  // chain's last vertex yet: uniformly on that point's entrance-pupil bounds' disk, as
  // connect draws for it. Thin lens: uniform on the lens disk, as the camera and connect draw
  // it (bounds_point unused). Pinhole: the pinhole, with a density of 1 standing for the
  // delta. point: world; pdf_per_mm2: the draw's density, which front_point_pdf gives for any
  // point.
  struct FrontPlaneDraw {
    Vec3f point;
    double pdf_per_mm2 = 0;
  };
  std::optional<FrontPlaneDraw> draw_front_point(Vec3f bounds_point, Vec2d u) const;
  double front_point_pdf(Vec3f bounds_point, Vec3f front_point) const;
  // The join of scene point `point` through the given front-plane point (world), drawn with
  // density pdf_per_mm2: connect's result for that draw (the realistic camera's weight and
  // pdf_direction use pdf_per_mm2 as connect uses its own density; the thin lens's and the
  // pinhole's are connect's for draw_front_point's density).
  std::optional<CameraConnection> connect_through(Vec3f point, Vec3f front_point, double pdf_per_mm2,
                                                  double wavelength_nm) const;

 private:
  std::optional<CameraConnection> connect_pinhole(const PinholeCamera& c, Vec3d p_camera) const;
  std::optional<CameraConnection> connect_thin_lens(const ThinLensCamera& c, Vec3d p_camera, Vec2d u) const;
  // The same through the given lens point (camera space, on the lens plane z = 0).
  std::optional<CameraConnection> connect_thin_lens_through(const ThinLensCamera& c, Vec3d p_camera,
                                                            Vec3d lens_point) const;
  std::optional<CameraConnection> connect_realistic(const RealisticCamera& c, Vec3d p_camera, Vec2d u,
                                                    double wavelength_nm) const;
  // The join of lens-frame point y (mm; p_camera in camera space, m) through front-plane point
  // p, drawn with density pdf_per_mm2 (cos_p: of the line y -> p with the axis), from its ray
  // leaving the lens toward the film (`out`) with the iris mask's transmission: the raster
  // position, weight and finish.
  std::optional<CameraConnection> finish_realistic(const RealisticCamera& c, Vec3d p_camera, Vec3d y_mm, Vec3d p_mm,
                                                   double cos_p, const LensRay& out, double transmission,
                                                   double pdf_per_mm2, double pdf_direction) const;
  // The radius of the disk around the axis on the front plane that every line from
  // lens-frame point y (mm, in front of the plane) that meets the front cap crosses.
  double enclosing_radius_mm(Vec3d y_mm) const;
  // The region of the front plane that connect draws from for lens-frame point y (mm),
  // without lens reflections.
  std::optional<FrontPlaneRegion> join_region(Vec3d y_mm) const;
  // pdf_direction_of_sample for the realistic camera's own ray, without lens reflections.
  double pdf_direction_of_film_ray(const CameraRay& ray, Vec3f camera_point, Vec3f scene_point) const;
  // pdf_direction's value for the realistic camera, from the ray traced scene -> film
  // (`out`, leaving the rear surface) and connect's density pdf_p_mm2 of the front point.
  double pdf_direction_realistic(const RealisticCamera& c, const LensRay& out, double cos_p, double pdf_p_mm2,
                                 double wavelength_nm) const;
  // The same for a reflecting lens, for the scene -> film trace `out` along lens_path
  // (scene -> film order) whose choices connect drew with probability pdf_p_mm2 includes.
  double pdf_direction_reflecting(const RealisticCamera& c, const LensRay& out, const LensPath& lens_path,
                                  double cos_p, double pdf_p_mm2, double wavelength_nm) const;
  // The same given P_film, the probability of the camera's choices along the path.
  double pdf_direction_with_film_choices(const RealisticCamera& c, const LensRay& out, double film_path_probability,
                                         double cos_p, double pdf_p_mm2, double wavelength_nm) const;
  // p_film p_rear P_film d^2 / cos^4 θ: the camera's density per unit étendue (1/mm^4).
  double camera_density_per_etendue(const RealisticCamera& c, double rear_pdf_mm2, double film_path_probability,
                                    double cos_film) const;
  struct FrontPlanePoint {
    Vec2d point_mm;
    double pdf_per_mm2;
  };
  std::optional<FrontPlanePoint> sample_with_ghosts(Vec3d y_mm, double enclosing_radius_mm, Vec2d u) const;
  double ghost_join_pdf(Vec3d y_mm, double enclosing_radius_mm, Vec2d q_mm) const;  // sample_with_ghosts' density at q
  std::optional<CameraConnection> finish(const Mat4& world_from_camera, Vec3d p_camera, Vec3d q_camera, Vec2d raster,
                                         int width, int height, double weight, double pdf_direction) const;

  const Camera& m_camera;
  Mat4 m_camera_from_world;
  // Realistic camera: the front surface's cap lies within z in [m_front_z_min_mm,
  // m_front_plane_z_mm] (lens frame); joins draw points on the plane z = m_front_plane_z_mm.
  double m_front_plane_z_mm = 0, m_front_z_min_mm = 0, m_front_radius_mm = 0;
  double m_pixel_area_mm2 = 0, m_film_area_mm2 = 0;
  std::shared_ptr<const EntrancePupilBounds> m_entrance;
  std::vector<std::array<int, 2>> m_ghost_paths;  // with traces_every_ghost: the lens's two-reflection paths
};

// Builds camera.entrance for the lens's current state (stop, iris, film distance).
void add_entrance_pupil_bounds(RealisticCamera& camera);

}  // namespace lr
