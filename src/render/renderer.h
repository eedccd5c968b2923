// Renders an image: tiles over oneTBB, path tracing every camera sample, statistics.
#pragma once
#include <array>
#include <cstdint>

#include "camera/camera.h"
#include "core/image.h"
#include "scene/accel.h"

namespace lr {

enum class PixelFilter { Box, Gaussian };

// Estimators the path tracer combines: both with multiple importance sampling (the
// default), or one alone (for tests and comparisons: all three converge to one image,
// except that BSDF sampling alone never reaches punctual lights).
enum class LightTransport { Mis, LightSamplingOnly, BsdfSamplingOnly };

struct RenderSettings {
  int width = 640, height = 426;
  int spp = 16;
  int max_depth = 5;          // path vertices after the camera (1: emitters seen directly; 2: direct light)
  uint64_t seed = 0;
  int threads = 0;            // 0 = all cores
  bool quiet = false;         // no progress bar
  PixelFilter filter = PixelFilter::Box;
  float gaussian_radius_px = 1.5f;
  float gaussian_sigma_px = 0.5f;
  LightTransport transport = LightTransport::Mis;
};

// Camera-ray survival by film radius, as a fraction of the film half-diagonal.
inline constexpr int kSurvivalBins = 20;

struct RenderStats {
  double render_s = 0;
  uint64_t camera_samples = 0;
  uint64_t camera_rays_passed = 0;  // left the front element
  uint64_t scene_rays = 0;          // Embree intersect + occlusion queries
  uint64_t nonfinite_samples = 0;   // dropped, never written
  std::array<uint64_t, kSurvivalBins> samples_by_radius{};
  std::array<uint64_t, kSurvivalBins> passed_by_radius{};
  double lens_survival() const { return camera_samples ? double(camera_rays_passed) / double(camera_samples) : 0.0; }
  // Survival near relative film radius r in [0,1] (0 = centre, 1 = corner).
  double lens_survival_at(double relative_radius) const;
  // Adds another render's (or tile's) times and counters.
  RenderStats& operator+=(const RenderStats& other);
};

struct RenderResult {
  ImageRgb image;  // film value per pixel: irradiance (realistic) or radiance (pinhole, thin lens)
  RenderStats stats;
};

RenderResult render_image(const Accel& accel, const Camera& camera, const RenderSettings& settings);

}  // namespace lr
