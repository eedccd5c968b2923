#include "lens/exit_pupil.h"

#include <cmath>

#include "core/error.h"

namespace lr {

double rear_sampling_radius_mm(const LensSystem& lens, double film_radius_mm) {
  const LensSystem::Surface& rear = lens.surfaces().back();
  const double a = rear.aperture_radius_mm;
  const double d = lens.rear_z_mm();
  const double r = rear.radius_mm;
  // Rim position: sag toward the film R - sign(R) sqrt(R^2 - a^2) (lens_system.h).
  const double z_rim = r == 0.0 ? d : d - (r - std::copysign(std::sqrt(std::max(0.0, r * r - a * a)), r));
  LR_CHECK(z_rim > 0.0);
  // The crossing height f(rho) = rho d / z(rho) + h |1 - d / z(rho)| grows with the height
  // rho on the surface (z(rho) is monotonic), so the rim bounds it.
  const double g = d / z_rim;
  return a * g + std::abs(film_radius_mm) * std::abs(1.0 - g);
}

}  // namespace lr
