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
#include <cstdint>
#include <optional>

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

// Radiance arriving at the camera along `ray` (direction unit), whose closest hit
// `first_hit` the caller has found (camera rays are intersected in coherent batches).
// *scene_rays counts the Embree queries (intersections and occlusion tests), the camera
// ray's included.
Rgb trace_path(const PathTracer& tracer, const Ray3f& ray, const std::optional<Hit>& first_hit, Sampler& sampler,
               uint64_t* scene_rays);

// The camera's share of --integrator light (render/light_tracer.h). Light tracing joins
// light-path vertices to the camera, which covers every path whose first vertex after the
// camera scatters by a non-delta lobe (or is an area emitter) and ends on a local emitter
// (area, point, spot). The camera path covers the rest, and nothing twice:
//  - light from the environment and directional lights, on any path;
//  - light from local emitters on paths whose first vertex scattered by a delta lobe
//    (mirrors, smooth glass and coatings seen by the camera), where no join is possible.
// The two shares partition the paths the path tracer sums, so their sum converges to its image.
Rgb trace_path_beside_light_tracing(const PathTracer& tracer, const Ray3f& ray, const std::optional<Hit>& first_hit,
                                    Sampler& sampler, uint64_t* scene_rays);

}  // namespace lr
