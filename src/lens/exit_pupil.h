// Where camera rays are drawn on the plane of the rear vertex (z = film distance, lens frame).
//
// Rear-element sampling: a disk centred on the axis that contains every point where a ray
// from the film point can cross that plane on its way into the lens. The rear surface is
// curved, so its rim is not on the vertex plane: a ray from an off-axis film point to the
// far side of the rim crosses the vertex plane OUTSIDE the clear semi-aperture a. A disk of
// radius a (the seed method) therefore misses light at the edge of the field (measured:
// the 22 mm wide angle loses about 60% of the irradiance at 90% of the half-diagonal).
//
// Exit-pupil sampling (issue 4): ExitPupilSampler.
#pragma once
#include <optional>
#include <vector>

#include "core/sampling.h"
#include "core/vec.h"
#include "lens/lens_system.h"

namespace lr {

// Radius (mm) of the disk on the rear-vertex plane that contains every crossing point of
// rays from a film point at distance film_radius_mm from the axis that hit the rear
// surface inside its clear aperture. With the rim at axial position z_rim (film at 0) and
// the vertex plane at d, the line from film height h through the rim point at height a
// meets the plane at height a d / z_rim + h |1 - d / z_rim| at most.
double rear_sampling_radius_mm(const LensSystem& lens, double film_radius_mm);

}  // namespace lr
