// Light tracing (issue 21, docs/light-transport.md): paths start on the lights, and their
// vertices are joined to the camera through the lens (camera/camera_importance.h). It finds
// what camera paths find only by chance: caustics, light from small lamps focused by
// mirrors and smooth glass onto diffuse surfaces, which next-event estimation cannot reach
// through a delta lobe. It takes those paths only, and the camera's share
// (trace_path_beside_light_tracing, render/integrator.h) everything else: a light path whose
// first bounce is not a delta lobe ends there, and the first vertex it joins to the camera
// is its second.
//
// A light path y0 (on a light) y1 ... carries beta, the path's contribution per unit area at
// its last vertex (Le |cos| / (pdf_position pdf_direction) at the start). At each vertex the
// BSDF is sampled with the incoming light direction as wo; the sample's radiance weight is
// turned into the adjoint one (Veach 1997, ch. 5):
//  - refraction: times eta^2 (f(wi -> wo) / n_o^2 = f(wo -> wi) / n_i^2, eq. 5.12), undoing
//    the radiance form's 1/eta^2;
//  - shading normals: times |n_s . wi| |n_g . wo| / (|n_g . wi| |n_s . wo|) (eq. 5.19), so
//    that the estimator converges to the path tracer's image, whose integrand uses the
//    shading cosine at the far end of each edge and the geometric one at the near end.
// --max-depth counts path vertices after the camera, the light's vertex included, as for the
// path tracer: y_k joined to the camera is a path of k + 1 vertices.
//
// Sampler dimensions (get_2d pairs) per light path: (light selection, -), light position,
// light direction, with join_lamps the lamp join's lens point, with manifold joins the
// highlights join's (chain, front-plane point); then per vertex y_k, k >= 1: camera join
// (k >= 2), (BSDF lobe, roulette), BSDF direction.
#pragma once
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "camera/camera_importance.h"
#include "core/rng.h"
#include "render/film_splat.h"
#include "render/lights.h"
#include "render/manifold_joins.h"
#include "render/materials.h"
#include "scene/accel.h"

namespace lr {

struct LightTracer {
  const Accel& accel;
  const MaterialTable& materials;
  const LightSet& lights;
  const CameraImportance& camera;
  int max_depth = 5;
  // The manifold joins (render/manifold_joins.h), null for none: an area light's point is
  // then also joined to the camera through a specular chain (the highlights join, weighted
  // against the camera's share, which hits the lamp: integrator.h).
  const ManifoldJoins* manifold = nullptr;
  // Whether an area light's point is joined to the camera too (the lamp seen directly, bdpt's
  // s = 1, t = 1), weighted against the camera's share that hits it (integrator.h's
  // lamp_join_camera, which must be set alike).
  bool join_lamps = false;
};

// The joins of a light path's first vertex, a point y of an area light, to the camera: the
// lamp seen directly (join_lamps: bdpt's s = 1, t = 1 join, weighted by the power heuristic
// against the camera rays that hit the lamp, integrator.h) and the highlights join (with
// manifold joins). trace_light_path draws them; the caller traces the joins of many light
// paths through the lens together (add_lamp_point_join_requests, then
// CameraImportance::connect_batch: the batched lens trace is several times cheaper per ray)
// and splats them (splat_lamp_point_joins). The lamp join's estimate is
// L_e(y -> p) |cos θ_y| W / pdf_y, W the connection's film weight (camera_importance.h).
struct LampPointJoins {
  bool lamp = false;  // the lamp join is drawn
  LightOrigin y;
  Vec2d u_lamp{0, 0};  // its lens sample
  double wavelength_nm = kWavelengthD_nm;
  std::optional<ManifoldJoins::HighlightJoin> highlight;
};
void add_lamp_point_join_requests(const LampPointJoins& joins, std::vector<CameraImportance::JoinRequest>* requests);
// connections: the answers to those requests, in their order.
void splat_lamp_point_joins(const LightTracer& tracer, const LampPointJoins& joins,
                            std::span<const std::optional<CameraConnection>> connections, std::vector<FilmSplat>* splats,
                            LightPathStats* stats);

// Traces one light path at wavelength_nm (the spectral camera's; else the d line), appends
// its joins of later vertices to the camera to *splats, and leaves its lamp point's joins in
// *lamp_point_joins (above).
void trace_light_path(const LightTracer& tracer, Sampler& sampler, double wavelength_nm, std::vector<FilmSplat>* splats,
                      LightPathStats* stats, LampPointJoins* lamp_point_joins);

}  // namespace lr
