#include "optics/prescription.h"

namespace lr {

SurfaceShape surface_shape_of(const LensSurfaceSpec& spec) {
  return SurfaceShape::make(spec.radius_mm, spec.conic, spec.asphere_coefficients, 0.5 * spec.aperture_diameter_mm);
}

}  // namespace lr
