// `--dump-rays FILE`: every surface hit of a subset of camera rays, for debugging a lens
// (Kolb's implementation had the same tool).
//
// Rays start on a regular grid of film points (film_points_per_axis^2 points, centred on
// the film of film_width_mm x film_height_mm; a single point per axis is the film centre)
// and aim at rear-element points drawn by concentric mapping of Owen-scrambled Sobol
// samples keyed on (seed, film point, ray) — the camera's rear-element sampling.
//
// CSV (comma separated, one header line, '.' decimal point), one row per step of a ray:
//   ray_id      0-based, film point major: ray_id = point * rays_per_point + k
//   film_x_mm, film_y_mm   the film point (lens frame, z = 0)
//   step        0 = the start on the film, then 1, 2, ... in the order the surfaces are met
//   surface     file-order index of the surface (0 = front element); -1 on step 0
//   x_mm, y_mm, z_mm       the hit point (lens frame: film at z = 0, +z toward the scene);
//               for missed_surface the point where the ray was when it missed
//   fate        start | passed (went on from here) | missed_surface | blocked_by_rim |
//               blocked_by_stop | total_internal_reflection. A ray that leaves the front
//               element ends with a row "exit" one millimetre along its outgoing direction.
#pragma once
#include <cstdint>
#include <string>

#include "optics/lens_system.h"

namespace lr {

// Throws InputError naming --dump-rays when the file cannot be written (nothing is left behind).
void write_ray_dump(const std::string& csv_path, const LensSystem& lens, double film_width_mm, double film_height_mm,
                    int film_points_per_axis, int rays_per_point, uint64_t seed);

}  // namespace lr
