// Renders an image: tiles over oneTBB, path tracing every camera sample, statistics.
//
// Samples are rendered in passes: each pass adds up to kPassSamples sample indices to every
// 16x16 tile (kTileSize), the tiles of a pass in parallel. The film sums are exact
// (accumulator.h), so the passes, their order and the tile scheduling never change a bit; the
// passes only bound how far apart tiles can be when a render stops early (an interrupt, a
// checkpoint) and how much work is lost with a stopped tile (none: tiles stop between passes).
#pragma once
#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <vector>

#include "camera/camera.h"
#include "core/image.h"
#include "render/aov.h"
#include "render/film.h"
#include "scene/accel.h"

namespace lr {

// Estimators the path tracer combines: both with multiple importance sampling (the
// default), or one alone (for tests and comparisons: all three converge to one image,
// except that BSDF sampling alone never reaches punctual lights).
enum class LightTransport { Mis, LightSamplingOnly, BsdfSamplingOnly };

// How light is found (issue 21): paths from the camera (path tracing with next-event
// estimation), paths from the lights joined to the camera through the lens (light tracing,
// render/light_tracer.h), or both joined in every way (bidirectional path tracing,
// render/bdpt.h). All three converge to the same image.
enum class Integrator { Path, Light, Bdpt };
const char* integrator_name(Integrator integrator);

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
  Integrator integrator = Integrator::Path;
  // bdpt through the realistic camera: joins through one reflection on mirrors and smooth glass
  // (render/manifold_joins.h).
  bool manifold_joins = true;
  AovSelection aovs;  // --aov, --aov-camera (render/aov.h)
};

// Camera-ray survival by film radius, as a fraction of the film half-diagonal.
inline constexpr int kSurvivalBins = 20;

struct RenderStats {
  double render_s = 0;
  uint64_t camera_samples = 0;
  uint64_t camera_rays_passed = 0;  // left the front element
  uint64_t scene_rays = 0;          // Embree intersect + occlusion queries
  uint64_t nonfinite_samples = 0;   // dropped, never written
  uint64_t out_of_range_samples = 0;  // a component >= FixedSum::kMaxSampleValue: dropped too
  uint64_t camera_joins = 0;         // light tracing, bdpt: light-path vertices joined to the camera
  uint64_t camera_joins_passed = 0;  // of those, rays that passed the lens and landed on the film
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
  AovImage aovs;   // settings.aovs' channels (none without)
  RenderStats stats;
};

// Sample indices [begin, end) of every pixel (the Sampler's sample index).
struct SampleRange {
  uint32_t begin = 0, end = 0;
  uint32_t count() const { return end - begin; }
  friend bool operator==(const SampleRange&, const SampleRange&) = default;
};

inline constexpr int kTileSize = 16;
inline constexpr uint32_t kPassSamples = 16;
int tile_count(int width, int height);

// A render of the samples `range` of every pixel, complete or not: the film's exact sums hold,
// for every tile t, the samples [range.begin, range.begin + tile_samples[t]) of its pixels.
struct RenderState {
  SampleRange range;
  Film film;
  std::vector<uint32_t> tile_samples;  // per tile, row-major over the tile grid
  RenderStats stats;                   // counters of those samples; render_s of every session
  bool complete() const;
  uint32_t min_tile_samples() const;
  uint32_t max_tile_samples() const;
};
// Nothing rendered yet. Throws InputError for invalid settings or a range beyond settings.spp.
RenderState make_render_state(const RenderSettings& settings, SampleRange range);

struct RenderControl {
  // When set (by a signal handler), tiles start no new pass and render_passes returns.
  const std::atomic<bool>* stop = nullptr;
  // Called between passes when at least checkpoint_interval_s have passed since the last
  // call (or the start), and not after the last pass.
  double checkpoint_interval_s = 0;
  std::function<void(const RenderState&)> checkpoint;
  // Called after each tile pass, from the worker threads, with the fraction of this call's
  // tile passes done (the Python module's progress callback): must be cheap and thread-safe.
  std::function<void(double fraction)> progress;
};

// Renders the samples of state.range that the state lacks, pass by pass, until it is
// complete or control.stop is set. `settings` must be those the state was made with.
// aov_lens: the image's real lens for the AOVs (AovRecorder) when `camera` is not it (the
// matched pinhole or thin lens of --camera-model); a realistic `camera` is its own.
void render_passes(const Accel& accel, const Camera& camera, const RenderSettings& settings, RenderState& state,
                   const RenderControl& control = {}, const RealisticCamera* aov_lens = nullptr);

// The whole image in one call: samples [0, spp) of every pixel, developed.
RenderResult render_image(const Accel& accel, const Camera& camera, const RenderSettings& settings);

}  // namespace lr
