// Bidirectional path tracing through the real lens (issue 21, docs/light-transport.md;
// Veach 1997, ch. 10). Each (pixel, sample) pair traces a camera subpath z0 z1 ... (z0 the
// camera vertex: the pinhole, the thin lens's point, or where the realistic camera's ray
// crosses the lens's front plane) and a light subpath y0 y1 ... (y0 on an area, point or spot
// light, or the environment or a directional light beyond the scene), and joins every prefix
// pair (s light vertices, t camera vertices) into a full path:
//  - s = 0: the camera subpath hits an emitter or escapes to the environment;
//  - s = 1: a light vertex drawn for z_{t-1} (as the light subpath draws y0) and joined;
//  - t = 1: y_{s-1} joined to the camera through the lens (camera/camera_importance.h),
//    splatted where it lands on the film; s = 1 only for an area light (an emitter seen
//    directly, and through a reflecting lens its ghosts; pbrt-v4 leaves that path to s = 0
//    alone; a point light is seen by neither, as by the path tracer);
//  - otherwise y_{s-1} and z_{t-1} joined by a shadow ray.
// Each contribution is weighted by the power heuristic over every strategy that could have
// made the same path (eq. 10.9), from the vertices' densities in area measure (solid angle
// toward a distant light); a delta lobe or a delta light takes its strategies out.
//
// The subpaths carry what the other two integrators carry: the camera subpath the path
// tracer's radiance weight (render/integrator.h), the light subpath the light tracer's
// adjoint weight (render/light_tracer.h: eta^2 back after a refraction, Veach eq. 5.19's
// shading-normal correction), so that every strategy estimates the path tracer's integrand
// and their weighted sum converges to its image (tests/render/bdpt_test.cpp).
//
// --max-depth counts vertices after the camera, the light's included (s + t - 1 at most).
// Sampler dimensions: the camera subpath draws from the camera sample's sampler (after the
// renderer's film and lens pairs) per vertex z_i, i >= 1: (BSDF lobe, roulette), BSDF
// direction; then per vertex the s = 1 light sample: (light selection, -), position,
// direction. The light subpath draws from its own: (light selection, -), position, direction,
// then per vertex (BSDF lobe, roulette), BSDF direction; then per vertex the lens point of
// its t = 1 join; then, with manifold joins, their front-plane point.
#pragma once
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "camera/camera.h"
#include "camera/camera_importance.h"
#include "core/rng.h"
#include "render/light_tracer.h"
#include "render/lights.h"
#include "render/manifold_joins.h"
#include "render/materials.h"
#include "scene/accel.h"

namespace lr {

struct BidirectionalTracer {
  const Accel& accel;
  const MaterialTable& materials;
  const LightSet& lights;
  const CameraImportance& camera;
  int max_depth = 5;
  // Joins through one reflection on a mirror or smooth glass (render/manifold_joins.h); null: none.
  const ManifoldJoins* manifold = nullptr;
};

// One vertex of a subpath.
struct PathVertex {
  enum class Kind : uint8_t { Camera, Surface, AreaLight, PointLight, DistantLight };
  Kind kind = Kind::Surface;
  bool delta = false;        // Surface: its subpath went on through a delta lobe
  bool connectible = false;  // Surface: it has a non-delta lobe to join through
  bool delta_light = false;  // a light vertex with a delta position or direction
  // Surface: the hit, normals toward the side its subpath arrived from. Lights and camera:
  // the position (and an area light's normal).
  SurfaceInteraction si;
  Vec3f w_arrival;           // unit, toward the previous vertex; DistantLight: toward the light
  Bsdf bsdf;                 // Surface: the BSDF, its frame and its terms for wo = w_arrival
  Framef frame;
  BsdfAtWo at_arrival;
  LightOrigin origin;        // AreaLight, PointLight
  // Camera subpath: the path tracer's throughput up to this vertex (the camera ray's weight
  // left out). Light subpath: the light tracer's, times the vertex's arrival factor
  // |n_s . w_arrival| / |n_g . w_arrival|.
  Rgb beta{1, 1, 1};
  Rgb sigma_a{0, 0, 0};      // absorption of the medium on the arrival side (1/m)
  bool in_medium = false;
  // Densities of this vertex, area measure (a distant light's and the vertex toward one:
  // solid angle): by its own subpath (fwd) and by the other one's direction (rev).
  double pdf_fwd = 0, pdf_rev = 0;
  // Camera subpath's z1: pdf_fwd as the weights compare it with the join of the light's own
  // vertex to the camera (s = 1, t = 1), which through a lens reflecting twice traces every
  // ghost path instead of drawing one (CameraImportance::connect_along_every_ghost).
  double pdf_fwd_against_light_join = 0;
};

// The camera subpath of one sample, kept between samples so that it is not reallocated.
struct BidirectionalScratch {
  std::vector<PathVertex> camera;
  std::vector<Vec2f> light_samples;  // per camera vertex: the s = 1 light sample's three pairs
};

// The light side of one sample, kept between samples likewise.
struct LightSubpath {
  std::vector<PathVertex> vertices;
  std::vector<Vec2d> lens_samples;                   // per vertex: its t = 1 join's lens point
  std::vector<CameraConnection> light_vertex_joins;  // the s = 1, t = 1 join's, one per lens path
  std::optional<ManifoldJoins::HighlightJoin> highlight;  // with manifold joins: y0's highlights join
};

// A sample in four steps, so that the joins to the camera of many samples (t = 1 and the
// highlights') go through the lens together (CameraImportance::connect_batch). Those
// strategies and their weights depend on the light subpath alone, and the two subpaths draw
// from their own samplers, so the steps of different samples may interleave in any order.
//
// 1. The light subpath from light_sampler, its joins' lens points, and with manifold joins
//    the highlight's chain.
void trace_light_side(const BidirectionalTracer& tracer, Sampler& light_sampler, double wavelength_nm,
                      LightSubpath* light, LightPathStats* stats);
// 2. The joins it asks of the camera (t = 1, and the highlight's), appended to *requests.
void add_camera_join_requests(const BidirectionalTracer& tracer, const LightSubpath& light, double wavelength_nm,
                              std::vector<CameraImportance::JoinRequest>* requests);
// 3. Given the camera's answers to those requests (CameraImportance::connect_batch, in their
//    order), the t = 1 strategies and the highlight, splatted into *splats (film value times
//    pixel area, as FilmSplat).
void splat_camera_joins(const BidirectionalTracer& tracer, LightSubpath& light,
                        std::span<const std::optional<CameraConnection>> joins, double wavelength_nm,
                        std::vector<FilmSplat>* splats, LightPathStats* stats);
// 4. The film value of the camera sample at wavelength_nm: the camera subpath and every
//    strategy with t >= 2, before the camera ray's weight (as trace_paths). camera_sample
//    made camera_ray (a reflecting lens's densities need it:
//    CameraImportance::pdf_direction_of_sample). A sample whose camera ray died in the lens
//    has only steps 1-3.
Rgb trace_bidirectional(const BidirectionalTracer& tracer, const CameraSample& camera_sample, const CameraRay& camera_ray,
                        const std::optional<Hit>& first_hit, Sampler& camera_sampler, const LightSubpath& light,
                        double wavelength_nm, BidirectionalScratch& scratch, LightPathStats* stats);

}  // namespace lr
