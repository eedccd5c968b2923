#include "app/lens_scaling.h"

#include <cmath>

#include "app/option_values.h"
#include "core/error.h"
#include "optics/lens_analysis.h"
#include "optics/lens_system.h"

namespace lr {

LensPrescription scale_prescription(LensPrescription p, double factor) {
  for (LensSurfaceSpec& s : p.surfaces) {
    s.radius_mm *= factor;
    s.thickness_mm *= factor;
    s.aperture_diameter_mm *= factor;
    // asphere_coefficients[j] multiplies r^(2j + 2).
    for (size_t j = 0; j < s.asphere_coefficients.size(); ++j)
      s.asphere_coefficients[j] *= std::pow(factor, -double(2 * j + 1));
  }
  if (p.nominal_focal_length_mm) *p.nominal_focal_length_mm *= factor;
  return p;
}

double scale_for_efl(const LensPrescription& prescription, double efl_mm) {
  const double efl = compute_paraxial_properties(LensSystem(prescription, 1.0)).efl_mm;
  if (!(efl > 0) || !std::isfinite(efl))
    throw InputError::for_option("--efl", prescription.name + " has no positive focal length (paraxial EFL " +
                                              format_significant(efl) + " mm) to scale");
  return efl_mm / efl;
}

}  // namespace lr
