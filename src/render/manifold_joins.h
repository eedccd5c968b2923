// Manifold joins of bidirectional path tracing (docs/light-transport.md, "Manifold joins"):
// the highlights a mirror or smooth glass shows of a small lamp, camera -> x (a delta
// reflection) -> y (an area light), which no join of light tracing or BDPT can make (both of
// the path's joins would be at x's delta lobe).
//
// The strategy: take the light subpath's y, draw a front-plane point p of the lens, find the
// reflection point x on each specular object by Newton's method (render/manifold.h), and join
// p through the lens to the film. The path's contribution per unit area of y and of p is
//   L_e(y -> x) R(x) T cos θ_p D,   D = dω_p / dA_y  (the generalised geometry term),
// so the estimate is that over pdf_y pdf_p, splatted where the lens puts the ray.
//
// The camera subpath makes the same path (s = 0) with density p_camera(ray) P_R (P_R: the
// probability of picking x's delta reflection) per unit cos θ_p dA_p dω_p, i.e.
// p_camera cos θ_p D P_R per unit dA_p dA_y. The two are weighted by the power heuristic.
// The seed of x depends on y and the object only (not on p), and p is drawn for the seed,
// so the manifold strategy's density of a camera path is known: the camera's side re-runs
// the solver from the same seed and counts the strategy only if it finds the same x. So the
// estimate is unbiased whatever the solver misses (there it is the camera's alone).
#pragma once
#include <cstdint>
#include <vector>

#include "camera/camera_importance.h"
#include "render/light_tracer.h"
#include "render/lights.h"
#include "render/materials.h"
#include "scene/accel.h"

namespace lr {

class ManifoldJoins {
 public:
  // The mesh placements whose material has a smooth (delta) reflection, with a bounding sphere
  // each. eye: the camera's position (world), which aims the seeds.
  ManifoldJoins(const Accel& accel, const MaterialTable& materials, const LightSet& lights,
                const CameraImportance& camera, Vec3f eye);
  bool empty() const { return m_objects.empty(); }

  // The joins of light point y (an area light's origin, as the light subpath drew it) through
  // one reflection on each specular object to the front-plane point drawn for u. Splats as
  // the t = 1 joins do (film value times pixel area), weighted against the camera's s = 0.
  void join_reflections(const LightOrigin& y, Vec2d u, double wavelength_nm, std::vector<FilmSplat>* splats,
                        LightPathStats* stats) const;

  // The power-heuristic weight of the camera subpath's s = 0 strategy for the path camera
  // point z0 -> x (a delta reflection, the camera's vertex with its BSDF prepared for the
  // direction toward z0) -> y (an area light's point, origin_at_hit's).
  double camera_weight(Vec3f z0, const SurfaceInteraction& x, const BsdfAtWo& at_x, const LightOrigin& y,
                       double wavelength_nm) const;

 private:
  struct SpecularObject {
    uint32_t instance;
    Vec3d centre;
    double radius;
  };
  const SpecularObject* object_of(uint32_t instance) const;

  const Accel& m_accel;
  const MaterialTable& m_materials;
  const LightSet& m_lights;
  const CameraImportance& m_camera;
  Vec3d m_eye;
  std::vector<SpecularObject> m_objects;
};

}  // namespace lr
