#include "lens/surface.h"

namespace lr {

SurfaceShape SurfaceShape::from_radius(double radius_mm) {
  if (radius_mm == 0) return {};
  return {.kind = SurfaceKind::Sphere, .radius_mm = radius_mm, .curvature_per_mm = 1.0 / radius_mm};
}

double SurfaceShape::sag_toward_film_mm(double height_mm) const {
  switch (kind) {
    case SurfaceKind::Flat: return 0;
    case SurfaceKind::Sphere: {
      // R - sign(R) sqrt(R^2 - h^2): the rim of a surface with R > 0 lies toward the film.
      // The subtraction loses |R| * 1e-16 (1e-11 mm on a 50 m plate), far below any
      // tolerance that reads it.
      const double r = radius_mm;
      return r - std::copysign(std::sqrt(std::max(0.0, r * r - height_mm * height_mm)), r);
    }
  }
  return 0;
}

}  // namespace lr
