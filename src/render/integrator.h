// Unidirectional path tracer: next-event estimation to the lights combined with BSDF
// sampling by multiple importance sampling with the power heuristic (Veach 1997, ch. 9),
// Russian roulette from the third vertex on.
//
// Sampler dimensions (get_2d pairs) per camera sample, fixed so that results are
// deterministic: [film jitter] [lens] — drawn by the renderer — then per path vertex that
// scatters: (light selection, BSDF lobe), light position, BSDF direction, and from the
// third vertex on (roulette, -). The Sampler is the main cost per vertex after Embree, so
// vertices without roulette do not draw its pair. The spectral camera's wavelength comes
// from a reserved dimension outside this sequence (Sampler::kWavelengthDimension), so the
// sequence is the same with and without it.
#pragma once
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>

#include "camera/camera.h"
#include "core/rng.h"
#include "render/lights.h"
#include "render/materials.h"
#include "render/renderer.h"
#include "scene/accel.h"

namespace lr {

class CameraImportance;
class ManifoldJoins;

struct PathTracer {
  const Accel& accel;
  const MaterialTable& materials;
  const LightSet& lights;
  int max_depth = 5;  // path vertices after the camera, the light's vertex included
  LightTransport transport = LightTransport::Mis;
  // Beside light tracing: the manifold joins (render/manifold_joins.h), null for none. The
  // camera's share then runs their caustic joins and weighs the paths they make too.
  const ManifoldJoins* manifold = nullptr;
  // Beside light tracing: the camera that the light side joins the lamps' points to (the lamp
  // seen directly, light_tracer.h); null where it does not. The camera path that hits a lamp
  // first is then weighted against that join.
  const CameraImportance* lamp_join_camera = nullptr;
};

// Beside light tracing: a camera ray as the camera made it, for the weights of the camera
// paths against the light side's joins that make the same paths.
struct CameraRayMade {
  const CameraSample* sample = nullptr;
  const CameraRay* ray = nullptr;
  Vec3f camera_point;  // the ray's camera vertex in the joins' terms (CameraImportance::camera_point)
  double wavelength_nm = kWavelengthD_nm;
};

// The most paths trace_paths takes at once (a chunk of camera samples).
inline constexpr size_t kPathWavefrontMax = 64;

// Radiance arriving at the camera along each of camera_rays (directions unit), whose closest
// hits first_hits the caller has found (camera rays are intersected in coherent batches); path
// i draws from *samplers[i]. The paths are traced side by side, a bounce at a time, each with
// the arithmetic of a path traced alone: the result of path i does not depend on the others.
// *scene_rays counts the Embree queries (intersections and occlusion tests), the camera
// rays' included. At most kPathWavefrontMax paths.
void trace_paths(const PathTracer& tracer, std::span<const Ray3f> camera_rays,
                 std::span<const std::optional<Hit>> first_hits, std::span<Sampler* const> samplers,
                 std::span<Rgb> radiance, uint64_t* scene_rays);

// The camera's share of --integrator light (render/light_tracer.h). The light tracer takes
// the caustic paths seen directly: light that leaves any light (area, point, spot,
// directional, the environment), is reflected or refracted by a delta lobe (a mirror, smooth
// glass), and reaches a vertex with a non-delta lobe that is joined to the camera.
// Next-event estimation cannot find them (it cannot pass a delta lobe) and BSDF sampling
// finds them only by hitting the lamp. This path tracer takes every other path, and nothing
// twice: an area emitter or the environment found right after a delta bounce counts only
// when the first vertex from the camera was a delta bounce too (what mirrors and glass show
// the camera) or is the emitter itself. The two shares partition the paths the path tracer
// sums, so their sum converges to its image (tests/render/light_tracing_test.cpp).
// The lamp seen directly (camera -> an area light) is weighted by the power heuristic against
// the light side's join of the lamp's point to the camera (tracer.lamp_join_camera).
// With manifold joins (tracer.manifold) the share includes their strategies as bdpt has them
// (bdpt.h): the caustic join at each non-delta vertex z of a path whose first vertex is a
// delta one (camera -> delta ... -> z -> a specular chain -> an area light, which neither
// tracer finds but by hitting the lamp: bdpt joins only where every vertex before z is a
// delta one, as its connections make the deeper paths), and the power-heuristic weight against them and against the light
// side's highlights join (camera -> a specular chain -> an area light) of every path that
// hits a lamp where they would have made it. made: each camera ray as the camera made it (its
// density in those weights depends on it); read only with either kind of join.
void trace_paths_beside_light_tracing(const PathTracer& tracer, std::span<const Ray3f> camera_rays,
                                      std::span<const std::optional<Hit>> first_hits,
                                      std::span<Sampler* const> samplers, std::span<const CameraRayMade> made,
                                      std::span<Rgb> radiance, uint64_t* scene_rays);

}  // namespace lr
