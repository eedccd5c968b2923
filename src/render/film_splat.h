// What a light path's joins to the camera leave on the film (light tracing, bidirectional
// path tracing, the manifold joins), and their counts.
#pragma once
#include <cstdint>

#include "core/vec.h"

namespace lr {

// One join of a light-path vertex to the camera: `value` is the integral over the pixel at
// `raster` of the film value it adds (film value times pixel area, px^2) for this one path.
struct FilmSplat {
  Vec2d raster;
  Rgb value;
};

struct LightPathStats {
  uint64_t scene_rays = 0;    // Embree queries: path segments and the joins' shadow rays
  uint64_t joins = 0;         // vertices joined to the camera (a lens point drawn)
  uint64_t joins_passed = 0;  // joins whose ray passed the lens and landed on the film
};

}  // namespace lr
