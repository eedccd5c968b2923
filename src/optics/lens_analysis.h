// First-order (paraxial) properties and focusing of a LensSystem.
// Conventions: axial positions are given relative to a vertex, in mm, positive toward
// the film; "focus distance" is measured from the film plane (pbrt's convention), in metres.
#pragma once
#include "optics/lens_system.h"

namespace lr {

struct ParaxialProperties {
  double efl_mm = 0;                        // effective focal length
  double bfd_mm = 0;                        // rear vertex -> rear focal point (= film distance for infinity focus)
  double ffd_mm = 0;                        // front focal point -> front vertex (> 0: focal point in front of the lens)
  double front_principal_plane_mm = 0;      // H, from the front vertex, positive toward the film
  double rear_principal_plane_mm = 0;       // H', from the rear vertex, positive toward the film
  double entrance_pupil_position_mm = 0;    // from the front vertex, positive toward the film
  double entrance_pupil_diameter_mm = 0;
  double exit_pupil_position_mm = 0;        // from the rear vertex, positive toward the film
  double exit_pupil_diameter_mm = 0;
  double f_number = 0;                      // EFL / entrance pupil diameter at the current stop
  double f_number_open = 0;                 // same, stop fully open
  double total_track_mm = 0;
  int limiting_surface = -1;                // surface that limits the axial beam (usually the stop)
};

// Paraxial (y-nu) trace at the lens's current stop diameter. Independent of film distance.
ParaxialProperties compute_paraxial_properties(const LensSystem& lens);

// Film distance (rear vertex to film, mm) that focuses an object at focus_distance_m from
// the film plane (+infinity: infinity focus), by the thick-lens model fitted to near-axis
// real rays (pbrt's method); agrees with the paraxial value. Throws InputError naming
// --focus if the distance is closer than the lens can focus (about 4 EFL), and naming the
// lens file if the lens forms no real image (EFL <= 0) or rays near the axis do not pass.
double film_distance_for_focus(const LensSystem& lens, double focus_distance_m);
// Film distance that focuses at infinity by the same thick-lens model (= BFD up to the
// near-axis ray's aberration, ~1e-7 relative); negative for a diverging lens.
double infinity_focus_film_distance(const LensSystem& lens);
// Inverse: object distance from the film plane (m) that is in focus at film_distance_mm;
// +infinity at or inside the infinity film distance. Throws like film_distance_for_focus
// for a lens without a real image. Beyond ~1e6 EFL the answer is limited by the film
// distance's own rounding (the film moves by f^2 / D).
double focus_distance_for_film(const LensSystem& lens, double film_distance_mm);
// Film distance of the smallest RMS spot (real rays filling the current stop) for an
// on-axis point at focus_distance_m; spherical aberration moves it away from the paraxial focus.
double best_focus_film_distance(const LensSystem& lens, double focus_distance_m);
// Stop diameter (mm) that gives the requested f-number (EFL / entrance pupil diameter).
// Throws InputError naming `--fstop` if it needs more than the fully open stop.
double stop_diameter_for_f_number(const LensSystem& lens, double f_number);

}  // namespace lr
