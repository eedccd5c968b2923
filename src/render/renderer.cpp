#include "render/renderer.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "core/denormals.h"
#include "core/error.h"
#include "core/progress.h"
#include "core/rng.h"
#include "core/spectrum.h"
#include "render/film.h"
#include "render/integrator.h"

namespace lr {

namespace {

constexpr int kTileSize = 16;

void validate(const RenderSettings& s) {
  if (s.width <= 0 || s.height <= 0) throw InputError::for_option("--resolution", "width and height must be positive");
  if (s.spp <= 0) throw InputError::for_option("--spp", "must be at least 1");
  if (s.max_depth < 1) throw InputError::for_option("--max-depth", "must be at least 1");
  if (s.threads < 0) throw InputError::for_option("--threads", "must be 0 (all cores) or positive");
  if (s.filter == PixelFilter::Gaussian && !(s.gaussian_radius_px > 0 && s.gaussian_sigma_px > 0))
    throw InputError::for_option("--filter", "Gaussian radius and sigma must be positive");
}

}  // namespace

RenderStats& RenderStats::operator+=(const RenderStats& other) {
  render_s += other.render_s;
  camera_samples += other.camera_samples;
  camera_rays_passed += other.camera_rays_passed;
  scene_rays += other.scene_rays;
  nonfinite_samples += other.nonfinite_samples;
  for (int b = 0; b < kSurvivalBins; ++b) {
    samples_by_radius[size_t(b)] += other.samples_by_radius[size_t(b)];
    passed_by_radius[size_t(b)] += other.passed_by_radius[size_t(b)];
  }
  return *this;
}

double RenderStats::lens_survival_at(double relative_radius) const {
  const int bin = std::clamp(int(relative_radius * kSurvivalBins), 0, kSurvivalBins - 1);
  const uint64_t n = samples_by_radius[size_t(bin)];
  return n ? double(passed_by_radius[size_t(bin)]) / double(n) : 0.0;
}

RenderResult render_image(const Accel& accel, const Camera& camera, const RenderSettings& settings) {
  validate(settings);
  const auto t0 = std::chrono::steady_clock::now();
  const Scene& scene = accel.scene();
  const MaterialTable materials(scene);
  const LightSet lights(scene, accel.bounds_min(), accel.bounds_max());
  const PathTracer tracer{accel, materials, lights, settings.max_depth, settings.transport};

  const int w = settings.width, h = settings.height;
  Film film(w, h, {settings.filter, settings.gaussian_radius_px, settings.gaussian_sigma_px});
  const int tiles_x = (w + kTileSize - 1) / kTileSize, tiles_y = (h + kTileSize - 1) / kTileSize;
  const size_t tile_count = size_t(tiles_x) * size_t(tiles_y);
  // Box tiles own disjoint pixels and merge at once; Gaussian tiles overlap by the filter
  // margin and are merged afterwards in tile order, for sums independent of scheduling.
  const bool defer_merge = settings.filter != PixelFilter::Box;
  std::vector<std::unique_ptr<FilmTile>> deferred(defer_merge ? tile_count : 0);

  const bool spectral = camera_is_spectral(camera);
  const SpectralSampler& spectrum = SpectralSampler::srgb();
  const double cx = 0.5 * w, cy = 0.5 * h;
  const double inv_half_diagonal = 1.0 / std::sqrt(cx * cx + cy * cy);
  std::vector<RenderStats> counters(tile_count);  // per tile: the sum is independent of the thread count
  ProgressBar progress("render", tile_count, settings.quiet);

  auto render_tile = [&](size_t tile) {
    const FlushDenormalsScope flush_denormals;
    const int x0 = int(tile % size_t(tiles_x)) * kTileSize, y0 = int(tile / size_t(tiles_x)) * kTileSize;
    const int x1 = std::min(w, x0 + kTileSize), y1 = std::min(h, y0 + kTileSize);
    auto film_tile = std::make_unique<FilmTile>(film.make_tile(x0, y0, x1, y1));
    RenderStats c;  // local: neighbouring tiles' counters would share cache lines
    // The tile's (pixel, sample) pairs in pixel-major order, in chunks of kCameraRayBatch:
    // each chunk's camera rays are generated together (the lens traced in one vectorised
    // batch), then its paths are traced and splatted in the same order as one by one. Every
    // pair keeps its own Sampler, so the result does not depend on the chunking.
    const int tile_w = x1 - x0;
    const uint64_t pairs = uint64_t(tile_w) * uint64_t(y1 - y0) * uint64_t(settings.spp);
    std::vector<Sampler> samplers;
    samplers.reserve(kCameraRayBatch);
    std::array<CameraSample, kCameraRayBatch> camera_samples;
    std::array<std::optional<CameraRay>, kCameraRayBatch> camera_rays;
    std::array<int, kCameraRayBatch> bins;
    std::array<Vec3f, kCameraRayBatch> film_weights;  // spectral camera: w(λ) / p(λ) per sample
    std::array<Ray3f, kCameraRayBatch> primary;
    std::array<std::optional<Hit>, kCameraRayBatch> primary_hits;
    static_assert(kCameraRayBatch <= Accel::kCoherentBatchMax);
    for (uint64_t first = 0; first < pairs; first += kCameraRayBatch) {
      const int count = int(std::min<uint64_t>(kCameraRayBatch, pairs - first));
      samplers.clear();
      for (int k = 0; k < count; ++k) {
        const uint64_t pair = first + uint64_t(k);
        const uint64_t local_pixel = pair / uint64_t(settings.spp);
        const int x = x0 + int(local_pixel % uint64_t(tile_w)), y = y0 + int(local_pixel / uint64_t(tile_w));
        const uint64_t pixel_index = uint64_t(y) * uint64_t(w) + uint64_t(x);
        Sampler& sampler = samplers.emplace_back(settings.seed, pixel_index, uint32_t(pair % uint64_t(settings.spp)));
        const Vec2d film_u = sampler.get_2d_double();
        const Vec2d lens_u = sampler.get_2d_double();
        const Vec2d raster{double(x) + film_u.x, double(y) + film_u.y};
        const double rx = raster.x - cx, ry = raster.y - cy;
        bins[size_t(k)] = std::min(int(std::sqrt(rx * rx + ry * ry) * inv_half_diagonal * kSurvivalBins), kSurvivalBins - 1);
        camera_samples[size_t(k)] = {raster, lens_u};
        if (spectral) {
          // Its own sampler dimension, outside the sequence: the other dimensions are those of
          // the RGB camera (core/spectrum.h).
          const WavelengthSample ws = spectrum.sample(sampler.get_2d_double_reserved(Sampler::kWavelengthDimension).x);
          camera_samples[size_t(k)].wavelength_nm = ws.wavelength_nm;
          film_weights[size_t(k)] = ws.film_weight;
        }
      }
      generate_rays_batch(camera, std::span(camera_samples.data(), size_t(count)),
                          std::span(camera_rays.data(), size_t(count)));
      // The chunk's surviving camera rays, neighbours on the film, intersected together.
      int traced = 0;
      for (int k = 0; k < count; ++k)
        if (const std::optional<CameraRay>& cr = camera_rays[size_t(k)]) primary[size_t(traced++)] = {cr->origin, cr->direction};
      accel.intersect_coherent(std::span(primary.data(), size_t(traced)), std::span(primary_hits.data(), size_t(traced)));
      traced = 0;
      for (int k = 0; k < count; ++k) {
        const int bin = bins[size_t(k)];
        ++c.camera_samples;
        ++c.samples_by_radius[size_t(bin)];
        Rgb value{0, 0, 0};
        if (const std::optional<CameraRay>& cr = camera_rays[size_t(k)]) {
          ++c.camera_rays_passed;
          ++c.passed_by_radius[size_t(bin)];
          const Rgb l = trace_path(tracer, primary[size_t(traced)], primary_hits[size_t(traced)], samplers[size_t(k)],
                                   &c.scene_rays);
          ++traced;
          value = l * cr->weight;
          if (spectral) value *= film_weights[size_t(k)];
        }
        if (!is_finite(value)) {
          ++c.nonfinite_samples;
          continue;
        }
        film_tile->add_sample(camera_samples[size_t(k)].raster, value);
      }
    }
    counters[tile] = c;
    if (defer_merge)
      deferred[tile] = std::move(film_tile);
    else
      film.merge_tile(*film_tile);
    progress.advance();
  };

  tbb::task_arena arena(settings.threads > 0 ? settings.threads : tbb::task_arena::automatic);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, tile_count, 1), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t t = r.begin(); t != r.end(); ++t) render_tile(t);
    });
  });
  for (const auto& t : deferred) film.merge_tile(*t);
  progress.finish();

  RenderResult result;
  result.image = film.develop();
  RenderStats& st = result.stats;
  for (const RenderStats& c : counters) st += c;
  st.render_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

}  // namespace lr
