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

#include "core/rng.h"
#include "render/lights.h"
#include "render/materials.h"
#include "render/renderer.h"
#include "scene/accel.h"

namespace lr {

struct PathTracer {
  const Accel& accel;
  const MaterialTable& materials;
  const LightSet& lights;
  int max_depth = 5;  // path vertices after the camera, the light's vertex included
  LightTransport transport = LightTransport::Mis;
};

// The most paths trace_paths takes at once (a chunk of camera samples).
inline constexpr size_t kPathWavefrontMax = 64;

// Radiance arriving at the camera along each of camera_rays (directions unit), whose closest
// hits first_hits the caller has found (camera rays are intersected in coherent batches); path
// i draws from *samplers[i]. The paths are traced side by side, a bounce at a time, each with
// the arithmetic of a path traced alone: the result of path i does not depend on the others.
// *scene_rays counts the Embree queries (intersections and occlusion tests), the camera
// rays' included. At most kPathWavefrontMax paths.
void trace_paths(const PathTracer& tracer, std::span<const Ray3f> camera_rays, std::span<const std::optional<Hit>> first_hits,
                 std::span<Sampler* const> samplers, std::span<Rgb> radiance, uint64_t* scene_rays);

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
void trace_paths_beside_light_tracing(const PathTracer& tracer, std::span<const Ray3f> camera_rays,
                                      std::span<const std::optional<Hit>> first_hits, std::span<Sampler* const> samplers,
                                      std::span<Rgb> radiance, uint64_t* scene_rays);

}  // namespace lr
