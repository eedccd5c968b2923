// Colour errors of a dispersive lens (issue 9; `lens info`, `lens plot --what chromatic`):
// axial colour, the film distance of focus against wavelength, and lateral colour, the film
// height of the chief ray against wavelength. Each wavelength is analysed on the lens with
// every medium at its index there (LensSystem::at_wavelength, exact formulas).
// Focus distances are from the film plane in metres (infinity allowed), as in lens_analysis.h.
#pragma once
#include <optional>
#include <span>
#include <vector>

#include "lens_tools/lens_plots.h"
#include "optics/lens_analysis.h"
#include "optics/lens_system.h"

namespace lr {

// Paraxial film distance (rear vertex to film, mm) that focuses an object at focus_distance_m
// (Gauss's equation from the principal planes of the y-nu trace; the BFD at infinity).
// NaN if the object is closer than the lens can image.
double paraxial_film_distance_for_focus(const ParaxialProperties& p, double focus_distance_m);

// Film distance at wavelength_nm: paraxial, and of the smallest RMS spot of real rays filling
// the current stop (a meridional fan, solved in closed form; spherochromatism included).
// NaN when no ray gets through.
double paraxial_film_distance_at(const LensSystem& lens, double wavelength_nm, double focus_distance_m);
double best_focus_film_distance_at(const LensSystem& lens, double wavelength_nm, double focus_distance_m);

struct AxialColor {
  double paraxial_mm = 0;  // paraxial film distance at F (486.1 nm) minus at C (656.3 nm)
  double real_mm = 0;      // the same for the best focus of real rays at the current stop
};
AxialColor compute_axial_color(const LensSystem& lens, double focus_distance_m);

// Film height (mm, on the film at the lens's film distance) of the real chief ray at
// wavelength_nm from the object point that the d-line chief ray from film height
// film_radius_mm comes from (at focus_distance_m, or the direction at infinity). nullopt when
// no chief ray gets through.
std::optional<double> chief_ray_film_height_mm(const LensSystem& lens, double film_radius_mm, double wavelength_nm,
                                               double focus_distance_m);

struct LateralColor {
  double field_fraction = 0;  // of the film half-diagonal, for the d-line chief ray
  double film_radius_mm = 0;
  std::optional<double> f_minus_c_mm;  // chief-ray film height at F minus at C
};
std::vector<LateralColor> compute_lateral_color(const LensSystem& lens, double film_half_diagonal_mm,
                                                std::span<const double> field_fractions, double focus_distance_m);

// Chromatic focal shift (`lens plot --what chromatic`): film distance of focus at 400-700 nm
// in 10 nm steps minus that at the d line, paraxial and best focus of real rays at the stop,
// for the object in focus at the d line at the lens's film distance. Empty for a lens that
// does not disperse.
Chart make_chromatic_chart(const LensSystem& lens);

}  // namespace lr
