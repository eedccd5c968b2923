// Monte Carlo estimates the camera and pupil tests share: film irradiance per unit radiance
// at a film point, once through the camera under test and once independently of it.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>

#include "camera/camera.h"
#include "core/rng.h"
#include "core/sampling.h"
#include "optics/lens_system.h"

namespace lr::test {

struct Estimate {
  double mean = 0, std_error = 0;
};

// The camera's estimate: the mean weight of generate_lens_ray over n uniform lens samples
// (a ray that dies in the lens weighs 0), Kolb et al. 1995 eq. 4.
inline Estimate mean_camera_weight(const RealisticCamera& camera, Vec2d film_point_mm, int n, uint64_t seed) {
  Pcg32 rng(seed);
  double sum = 0, sum2 = 0;
  for (int i = 0; i < n; ++i) {
    const auto r = generate_lens_ray(camera, film_point_mm, {rng.next_double(), rng.next_double()});
    const double w = r ? r->weight : 0.0;
    sum += w;
    sum2 += w * w;
  }
  const double mean = sum / n;
  return {mean, std::sqrt(std::max(0.0, sum2 / n - mean * mean) / n)};
}

// Independent of the camera: E(x) / L = integral of cos(theta) d omega over the directions
// from x that pass the lens, the projected solid angle of the exit pupil. Cosine-weighted
// directions traced straight through the lens; pi times the passing fraction.
inline Estimate projected_solid_angle_by_directions(const LensSystem& lens, Vec2d film_point_mm, int n, uint64_t seed) {
  Pcg32 rng(seed);
  int passed = 0;
  for (int i = 0; i < n; ++i) {
    const Vec3f w = cosine_sample_hemisphere({rng.next_float(), rng.next_float()});
    LensRay out;
    passed += lens.trace_from_film({{film_point_mm.x, film_point_mm.y, 0}, normalize(vec_cast<double>(w))}, &out).passed();
  }
  const double p = double(passed) / n;
  return {std::numbers::pi * p, std::numbers::pi * std::sqrt(p * (1 - p) / n)};
}

}  // namespace lr::test
