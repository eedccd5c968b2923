#include "render/renderer.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <mutex>
#include <optional>
#include <span>

#include "core/denormals.h"
#include "core/error.h"
#include "core/progress.h"
#include "core/rng.h"
#include "core/spectrum.h"
#include "render/bdpt.h"
#include "render/integrator.h"
#include "render/light_tracer.h"
#include "render/manifold_joins.h"

namespace lr {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

FilterSettings filter_of(const RenderSettings& s) { return {s.filter, s.gaussian_radius_px, s.gaussian_sigma_px}; }

void validate(const RenderSettings& s) {
  if (s.width <= 0 || s.height <= 0) throw InputError::for_option("--resolution", "width and height must be positive");
  if (s.spp <= 0) throw InputError::for_option("--spp", "must be at least 1");
  if (s.max_depth < 1) throw InputError::for_option("--max-depth", "must be at least 1");
  if (s.threads < 0) throw InputError::for_option("--threads", "must be 0 (all cores) or positive");
  if (s.filter == PixelFilter::Gaussian && !(s.gaussian_radius_px > 0 && s.gaussian_sigma_px > 0))
    throw InputError::for_option("--filter", "Gaussian radius and sigma must be positive");
  // Light paths' splats (light tracing, bdpt's t = 1 joins) carry no sample of their own:
  // their spread is not in sum(w L^2).
  if (s.aovs.variance && s.integrator != Integrator::Path)
    throw InputError::for_option("--aov", std::string("variance needs --integrator path (") +
                                              integrator_name(s.integrator) +
                                              ": light-path splats are not samples of a pixel)");
  // The fixed-point sums' range (accumulator.h) holds for this many samples reaching a pixel.
  const uint64_t footprint = uint64_t(Film(1, 1, filter_of(s)).footprint_px());
  if (uint64_t(s.spp) * footprint > FixedSum::kMaxContributions)
    throw InputError::for_option("--spp", "at most " + std::to_string(FixedSum::kMaxContributions / footprint) +
                                              " with this filter, got " + std::to_string(s.spp));
  // Light tracing: every light path may splat once per vertex into one pixel's sums, each
  // splat below kMaxSampleValue / (width height) (the renderer drops larger ones), and a
  // pixel receives at most width height spp max_depth footprint of them.
  if (s.integrator != Integrator::Path &&
      uint64_t(s.spp) * uint64_t(s.max_depth) * footprint > FixedSum::kMaxContributions)
    throw InputError::for_option(
        "--spp", "at most " + std::to_string(FixedSum::kMaxContributions / (footprint * uint64_t(s.max_depth))) +
                     " with --integrator " + integrator_name(s.integrator) + " at this --max-depth and filter, got " +
                     std::to_string(s.spp));
}

struct TileRect {
  int x0, y0, x1, y1;
};

// Path traces the samples of a range for the pixels of one tile.
class TileRenderer {
 public:
  TileRenderer(const Accel& accel, const Camera& camera, const RenderSettings& settings, const AovLayout& aovs,
               const RealisticCamera* aov_lens)
      : m_camera(camera),
        m_spectral(camera_is_spectral(camera)),
        m_settings(settings),
        m_materials(accel.scene()),
        m_lights(accel.scene(), accel.bounds_min(), accel.bounds_max()),
        m_tracer{accel, m_materials, m_lights, settings.max_depth, settings.transport},
        m_importance(camera, settings.integrator != Integrator::Path),
        m_light_tracer{accel, m_materials, m_lights, m_importance, settings.max_depth},
        m_manifold(manifold_joins(accel, camera, settings)),
        m_bidirectional{accel,        m_materials,        m_lights,
                        m_importance, settings.max_depth, m_manifold && !m_manifold->empty() ? &*m_manifold : nullptr} {
    if (m_beside_light_tracing) {
      m_tracer.manifold = m_light_tracer.manifold = m_bidirectional.manifold;
      // The lamps seen directly are joined to the camera where a join is one lens path (through
      // a lens that reflects, a camera ray finds them along every ghost, which one join does not).
      m_light_tracer.join_lamps = !m_importance.traces_every_ghost();
      if (m_light_tracer.join_lamps) m_tracer.lamp_join_camera = &m_importance;
    }
    const double cx = 0.5 * settings.width, cy = 0.5 * settings.height;
    m_centre = {cx, cy};
    const double bins_per_px = kSurvivalBins / std::sqrt(cx * cx + cy * cy);
    m_bin_scale2 = bins_per_px * bins_per_px;
    if (aovs.slots() > 0) {
      if (!aov_lens) aov_lens = std::get_if<RealisticCamera>(&camera);
      m_aovs.emplace(accel, m_materials, aovs, camera, aov_lens);
    }
  }

  // The tile's (pixel, sample) pairs in pixel-major order, in chunks of kCameraRayBatch:
  // each chunk's camera rays are generated together (the lens traced in one vectorised
  // batch), then its paths are traced and splatted. Every pair has its own Sampler, keyed on
  // (seed, pixel, sample index), so neither the chunking nor the passes change a sample.
  void render(const TileRect& rect, SampleRange samples, FilmTile& film_tile, std::vector<FilmSplat>& splats,
              RenderStats& c) const {
    const uint64_t tile_w = uint64_t(rect.x1 - rect.x0), n = samples.count();
    const uint64_t pairs = tile_w * uint64_t(rect.y1 - rect.y0) * n;
    Chunk chunk;
    for (uint64_t first = 0; first < pairs; first += kCameraRayBatch) {
      chunk.samplers.clear();
      chunk.pixels_started = 0;
      const int count = int(std::min<uint64_t>(kCameraRayBatch, pairs - first));
      for (int k = 0; k < count; ++k) {
        const uint64_t pair = first + uint64_t(k);
        const uint64_t local_pixel = pair / n;
        const int x = rect.x0 + int(local_pixel % tile_w), y = rect.y0 + int(local_pixel / tile_w);
        start_sample(chunk, k, x, y, samples.begin + uint32_t(pair % n), pair % n == 0 || k == 0);
      }
      draw_camera_samples(chunk, count);
      trace_chunk(chunk, count, film_tile, splats, c);
    }
    if (m_settings.integrator == Integrator::Light) render_light_paths(rect, samples, splats, c);
  }

  // Light tracing: beside each camera sample (which adds its pixel's weight and the camera's
  // share, integrator.h), one light path per (pixel, sample) pair of the tile, keyed on the
  // pair with its own seed, so that passes, shards and threads see the same paths. Its joins
  // go to *splats, each divided by width x height: with width x height x spp light paths in
  // all, a pixel's value sum then gains spp times the light tracer's share of its mean film
  // value, as the camera samples' sums hold spp times theirs. The joins of the paths' lamp
  // points (light_tracer.h) go through the lens kCameraRayBatch paths at a time; the splats'
  // order does not matter to the fixed-point sums.
  void render_light_paths(const TileRect& rect, SampleRange samples, std::vector<FilmSplat>& splats,
                          RenderStats& c) const {
    LightPathBatch batch;
    int pending = 0;
    const auto finish_lamp_point_joins = [&] {
      batch.requests.clear();
      for (int k = 0; k < pending; ++k) {
        batch.first[size_t(k)] = batch.requests.size();
        add_lamp_point_join_requests(batch.lamp_points[size_t(k)], &batch.requests);
      }
      batch.first[size_t(pending)] = batch.requests.size();
      batch.connections.resize(batch.requests.size());
      m_importance.connect_batch(batch.requests, batch.connections);
      for (int k = 0; k < pending; ++k) {
        batch.path_splats.clear();
        LightPathStats ls;
        const size_t first = batch.first[size_t(k)], count = batch.first[size_t(k) + 1] - first;
        splat_lamp_point_joins(m_light_tracer, batch.lamp_points[size_t(k)],
                               std::span(batch.connections.data() + first, count), &batch.path_splats, &ls);
        add_light_path_stats(ls, c);
        add_splats(batch.path_splats, batch.film_weights[size_t(k)], splats, c);
      }
      pending = 0;
    };
    for (int y = rect.y0; y < rect.y1; ++y)
      for (int x = rect.x0; x < rect.x1; ++x)
        for (uint32_t s = samples.begin; s < samples.end; ++s) {
          Sampler sampler(m_settings.seed ^ kLightPathSeed, uint64_t(y) * uint64_t(m_settings.width) + uint64_t(x), s);
          double wavelength_nm = kWavelengthD_nm;
          Vec3f film_weight{1, 1, 1};
          if (m_spectral) {
            const WavelengthSample ws =
                SpectralSampler::srgb().sample(sampler.get_1d_double_reserved(Sampler::kWavelengthDimension));
            wavelength_nm = ws.wavelength_nm;
            film_weight = ws.film_weight;
          }
          batch.path_splats.clear();
          LightPathStats ls;
          trace_light_path(m_light_tracer, sampler, wavelength_nm, &batch.path_splats, &ls,
                           &batch.lamp_points[size_t(pending)]);
          add_light_path_stats(ls, c);
          add_splats(batch.path_splats, film_weight, splats, c);
          batch.film_weights[size_t(pending)] = film_weight;
          if (++pending == kCameraRayBatch) finish_lamp_point_joins();
        }
    finish_lamp_point_joins();
  }

 private:
  struct Chunk {
    std::vector<Sampler> samplers;
    // The chunk's pixels' dimension keys, which their samplers draw from.
    std::array<PixelSequence, kCameraRayBatch> sequences;
    int pixels_started = 0;
    std::array<CameraSample, kCameraRayBatch> camera_samples;
    std::array<std::optional<CameraRay>, kCameraRayBatch> camera_rays;
    std::array<int, kCameraRayBatch> bins;
    std::array<Vec3f, kCameraRayBatch> film_weights;  // spectral camera: w(λ) / p(λ) per sample
    std::array<Ray3f, kCameraRayBatch> primary;
    std::array<std::optional<Hit>, kCameraRayBatch> primary_hits;
    // The path tracer's: each primary ray's sampler and the radiance its path brings back.
    std::array<Sampler*, kCameraRayBatch> primary_samplers;
    std::array<CameraRayMade, kCameraRayBatch> primary_made;  // beside light tracing: each primary ray's
    std::array<Rgb, kCameraRayBatch> path_radiance;
    // Bidirectional path tracing: each sample's keys (for its light path) and scratch space,
    // its light subpath, and the chunk's joins to the camera (sample k's from join_first[k]).
    std::array<uint64_t, kCameraRayBatch> pixel_indices;
    std::array<uint32_t, kCameraRayBatch> sample_indices;
    std::array<std::array<int, 2>, kCameraRayBatch> pixels;  // each sample's (x, y)
    BidirectionalScratch bidirectional;
    std::array<LightSubpath, kCameraRayBatch> light_subpaths;
    std::vector<CameraImportance::JoinRequest> join_requests;
    std::vector<std::optional<CameraConnection>> joins;
    std::array<size_t, kCameraRayBatch + 1> join_first;
    std::vector<FilmSplat> path_splats;
    // With AOVs: each sample's film value, whether it went into the film, its AOV slot values.
    std::array<Rgb, kCameraRayBatch> values;
    std::array<bool, kCameraRayBatch> kept;
    std::vector<float> aov_values;
    Chunk() { samplers.reserve(kCameraRayBatch); }
  };
  static_assert(kCameraRayBatch <= Accel::kCoherentBatchMax && kCameraRayBatch <= kPathWavefrontMax);

  // Sample k's sampler, at pixel (x, y). new_pixel: the first sample of its pixel in the chunk
  // (the chunk's samples are pixel-major).
  void start_sample(Chunk& chunk, int k, int x, int y, uint32_t sample_index, bool new_pixel) const {
    const uint64_t pixel_index = uint64_t(y) * uint64_t(m_settings.width) + uint64_t(x);
    if (new_pixel) chunk.sequences[size_t(chunk.pixels_started++)] = PixelSequence(m_settings.seed, pixel_index);
    chunk.samplers.emplace_back(chunk.sequences[size_t(chunk.pixels_started - 1)], sample_index);
    chunk.pixel_indices[size_t(k)] = pixel_index;
    chunk.sample_indices[size_t(k)] = sample_index;
    chunk.pixels[size_t(k)] = {x, y};
  }

  // The chunk's camera samples from their samplers' first two pairs, two samples' draws at a
  // time (Sampler::get_2d_double_pairs_of_two).
  void draw_camera_samples(Chunk& chunk, int count) const {
    for (int k = 0; k < count; k += 2) {
      std::array<Vec2d, 2> u[2];
      if (k + 1 < count)
        Sampler::get_2d_double_pairs_of_two(chunk.samplers[size_t(k)], chunk.samplers[size_t(k + 1)], u[0].data(),
                                            u[1].data());
      else
        u[0] = chunk.samplers[size_t(k)].get_2d_double_pairs<2>();
      for (int i = k; i < std::min(k + 2, count); ++i) finish_camera_sample(chunk, i, u[i - k][0], u[i - k][1]);
    }
  }

  // Sample k's camera sample from its film and lens draws.
  void finish_camera_sample(Chunk& chunk, int k, Vec2d film_u, Vec2d lens_u) const {
    Sampler& sampler = chunk.samplers[size_t(k)];
    const auto [x, y] = chunk.pixels[size_t(k)];
    const Vec2d raster{double(x) + film_u.x, double(y) + film_u.y};
    const double rx = raster.x - m_centre.x, ry = raster.y - m_centre.y;
    chunk.bins[size_t(k)] = survival_bin((rx * rx + ry * ry) * m_bin_scale2);
    chunk.camera_samples[size_t(k)] = {raster, lens_u};
    if (m_spectral) {
      // Its own sampler dimension, outside the sequence: the other dimensions are those of the
      // RGB camera (core/spectrum.h).
      const WavelengthSample ws =
          SpectralSampler::srgb().sample(sampler.get_1d_double_reserved(Sampler::kWavelengthDimension));
      chunk.camera_samples[size_t(k)].wavelength_nm = ws.wavelength_nm;
      chunk.film_weights[size_t(k)] = ws.film_weight;
    }
  }

  void trace_chunk(Chunk& chunk, int count, FilmTile& film_tile, std::vector<FilmSplat>& splats, RenderStats& c) const {
    generate_rays_batch(m_camera, std::span(chunk.camera_samples.data(), size_t(count)),
                        std::span(chunk.camera_rays.data(), size_t(count)));
    // The chunk's surviving camera rays, neighbours on the film, intersected together.
    int traced = 0;
    for (int k = 0; k < count; ++k)
      if (const std::optional<CameraRay>& cr = chunk.camera_rays[size_t(k)]) {
        chunk.primary_samplers[size_t(traced)] = &chunk.samplers[size_t(k)];
        if (m_beside_light_tracing)
          chunk.primary_made[size_t(traced)] = {.sample = &chunk.camera_samples[size_t(k)],
                                                .ray = &*cr,
                                                .camera_point = m_importance.camera_point(*cr),
                                                .wavelength_nm = wavelength_of(chunk, k)};
        chunk.primary[size_t(traced++)] = {cr->origin, cr->direction};
      }
    m_tracer.accel.intersect_coherent(std::span(chunk.primary.data(), size_t(traced)),
                                      std::span(chunk.primary_hits.data(), size_t(traced)));
    if (!m_bdpt) {
      const auto paths = size_t(traced);
      if (m_beside_light_tracing)
        trace_paths_beside_light_tracing(
            m_tracer, std::span(chunk.primary.data(), paths), std::span(chunk.primary_hits.data(), paths),
            std::span(chunk.primary_samplers.data(), paths), std::span(chunk.primary_made.data(), paths),
            std::span(chunk.path_radiance.data(), paths), &c.scene_rays);
      else
        trace_paths(m_tracer, std::span(chunk.primary.data(), paths), std::span(chunk.primary_hits.data(), paths),
                    std::span(chunk.primary_samplers.data(), paths), std::span(chunk.path_radiance.data(), paths),
                    &c.scene_rays);
    }
    if (m_bdpt) trace_light_subpaths(chunk, count, splats, c);
    traced = 0;
    for (int k = 0; k < count; ++k) {
      const int bin = chunk.bins[size_t(k)];
      ++c.camera_samples;
      ++c.samples_by_radius[size_t(bin)];
      Rgb value{0, 0, 0};
      if (const std::optional<CameraRay>& cr = chunk.camera_rays[size_t(k)]) {
        ++c.camera_rays_passed;
        ++c.passed_by_radius[size_t(bin)];
        value = m_bdpt ? trace_camera_subpath(chunk, k, *cr, chunk.primary_hits[size_t(traced)], c)
                       : chunk.path_radiance[size_t(traced)];
        value *= cr->weight;
        if (m_spectral) value *= chunk.film_weights[size_t(k)];
        ++traced;
      }
      if (m_aovs) {
        chunk.values[size_t(k)] = value;
        chunk.kept[size_t(k)] = false;
      }
      if (!is_finite(value)) {
        ++c.nonfinite_samples;
        continue;
      }
      if (!(max_abs_component(value) < FixedSum::kMaxSampleValue)) {
        ++c.out_of_range_samples;
        continue;
      }
      film_tile.add_sample(chunk.camera_samples[size_t(k)].raster, value);
      if (m_aovs) chunk.kept[size_t(k)] = true;
    }
    if (m_aovs) record_aovs(chunk, count, traced, film_tile);
  }

  void record_aovs(Chunk& chunk, int count, int traced, FilmTile& film_tile) const {
    const size_t slots = size_t(m_aovs->slots());
    chunk.aov_values.resize(size_t(count) * slots);
    m_aovs->record(std::span(chunk.camera_samples.data(), size_t(count)),
                   std::span(chunk.camera_rays.data(), size_t(count)),
                   std::span(chunk.primary_hits.data(), size_t(traced)), std::span(chunk.values.data(), size_t(count)),
                   std::span(chunk.kept.data(), size_t(count)), chunk.aov_values);
    for (int k = 0; k < count; ++k)
      film_tile.add_aov_sample(chunk.camera_samples[size_t(k)].raster, chunk.aov_values.data() + size_t(k) * slots);
  }

  // Bidirectional path tracing, the light side of the chunk's samples (render/bdpt.h, steps
  // 1-3): each sample's light subpath, keyed on its (pixel, sample) pair with its own seed
  // (as light tracing's) at the camera sample's wavelength, even where the camera's ray died
  // in the lens; then their joins to the camera (t = 1 and the highlights) through the lens
  // together, and their splats, as light tracing's.
  void trace_light_subpaths(Chunk& chunk, int count, std::vector<FilmSplat>& splats, RenderStats& c) const {
    chunk.join_requests.clear();
    for (int k = 0; k < count; ++k) {
      Sampler light_sampler(m_settings.seed ^ kLightPathSeed, chunk.pixel_indices[size_t(k)],
                            chunk.sample_indices[size_t(k)]);
      LightPathStats ls;
      LightSubpath& light = chunk.light_subpaths[size_t(k)];
      trace_light_side(m_bidirectional, light_sampler, wavelength_of(chunk, k), &light, &ls);
      c.scene_rays += ls.scene_rays;
      chunk.join_first[size_t(k)] = chunk.join_requests.size();
      add_camera_join_requests(m_bidirectional, light, wavelength_of(chunk, k), &chunk.join_requests);
    }
    chunk.join_first[size_t(count)] = chunk.join_requests.size();
    chunk.joins.resize(chunk.join_requests.size());
    m_importance.connect_batch(chunk.join_requests, chunk.joins);
    for (int k = 0; k < count; ++k) {
      chunk.path_splats.clear();
      LightPathStats ls;
      const size_t first = chunk.join_first[size_t(k)];
      splat_camera_joins(m_bidirectional, chunk.light_subpaths[size_t(k)],
                         std::span(chunk.joins).subspan(first, chunk.join_first[size_t(k) + 1] - first),
                         wavelength_of(chunk, k), &chunk.path_splats, &ls);
      add_light_path_stats(ls, c);
      add_splats(chunk.path_splats, film_weight_of(chunk, k), splats, c);
    }
  }

  // Bidirectional path tracing, the camera side of sample k (step 4), after
  // trace_light_subpaths: the camera sample's value (before the ray weight and the spectral
  // weight).
  Rgb trace_camera_subpath(Chunk& chunk, int k, const CameraRay& camera_ray, const std::optional<Hit>& first_hit,
                           RenderStats& c) const {
    LightPathStats ls;
    const Rgb value = trace_bidirectional(m_bidirectional, chunk.camera_samples[size_t(k)], camera_ray, first_hit,
                                          chunk.samplers[size_t(k)], chunk.light_subpaths[size_t(k)],
                                          wavelength_of(chunk, k), chunk.bidirectional, &ls);
    c.scene_rays += ls.scene_rays;
    return value;
  }

  double wavelength_of(const Chunk& chunk, int k) const {
    return m_spectral ? chunk.camera_samples[size_t(k)].wavelength_nm : kWavelengthD_nm;
  }
  Vec3f film_weight_of(const Chunk& chunk, int k) const {
    return m_spectral ? chunk.film_weights[size_t(k)] : Vec3f{1, 1, 1};
  }

  // A light path's joins into *splats, each divided by width x height (render_light_paths).
  static void add_light_path_stats(const LightPathStats& ls, RenderStats& c) {
    c.scene_rays += ls.scene_rays;
    c.camera_joins += ls.joins;
    c.camera_joins_passed += ls.joins_passed;
  }

  void add_splats(std::vector<FilmSplat>& path_splats, Vec3f film_weight, std::vector<FilmSplat>& splats,
                  RenderStats& c) const {
    const float inv_pixels = float(1.0 / (double(m_settings.width) * double(m_settings.height)));
    for (FilmSplat& splat : path_splats) {
      if (m_spectral) splat.value *= film_weight;
      if (!is_finite(splat.value)) {
        ++c.nonfinite_samples;
        continue;
      }
      if (!(max_abs_component(splat.value) < FixedSum::kMaxSampleValue)) {
        ++c.out_of_range_samples;
        continue;
      }
      splats.push_back({splat.raster, splat.value * inv_pixels});
    }
  }

  // The survival bin of a sample at radius r from the film's centre, floor(r * bins / half
  // diagonal), from s = that quantity squared: floor(sqrt(s)) = floor(sqrt(floor(s))), so an
  // integer square-root table replaces a square root per camera sample.
  static int survival_bin(double s) {
    static constexpr auto kIntegerRoots = [] {
      std::array<uint8_t, kSurvivalBins * kSurvivalBins> roots{};
      for (int b = 0; b < kSurvivalBins; ++b)
        for (int v = b * b; v < (b + 1) * (b + 1); ++v) roots[size_t(v)] = uint8_t(b);
      return roots;
    }();
    return s < double(kSurvivalBins * kSurvivalBins) ? kIntegerRoots[size_t(s)] : kSurvivalBins - 1;
  }

  static float max_abs_component(Rgb v) { return std::max({std::abs(v.x), std::abs(v.y), std::abs(v.z)}); }

  std::optional<ManifoldJoins> manifold_joins(const Accel& accel, const Camera& camera, const RenderSettings& s) const {
    if (s.integrator == Integrator::Path || !s.manifold_joins) return std::nullopt;
    // The seeds' eye: the pinhole, the thin lens's centre, the realistic camera's film centre.
    const Vec3d eye = std::visit([](const auto& c) { return c.world_from_camera.apply_point({0, 0, 0}); }, camera);
    return std::make_optional<ManifoldJoins>(accel, m_materials, m_lights, m_importance, vec_cast<float>(eye),
                                             int64_t(s.width) * s.height);
  }

  // Light paths draw from their own sequence: the camera sample of the same pair uses (seed, pixel, sample).
  static constexpr uint64_t kLightPathSeed = 0x9e3779b97f4a7c15ull;

  const Camera& m_camera;
  const bool m_spectral;
  const RenderSettings& m_settings;
  const bool m_beside_light_tracing = m_settings.integrator == Integrator::Light;
  const bool m_bdpt = m_settings.integrator == Integrator::Bdpt;
  MaterialTable m_materials;
  LightSet m_lights;
  PathTracer m_tracer;
  CameraImportance m_importance;
  LightTracer m_light_tracer;
  std::optional<ManifoldJoins> m_manifold;
  BidirectionalTracer m_bidirectional;
  // Light tracing: a batch of light paths' lamp-point joins (render_light_paths).
  struct LightPathBatch {
    std::array<LampPointJoins, kCameraRayBatch> lamp_points;
    std::array<Vec3f, kCameraRayBatch> film_weights;
    std::array<size_t, kCameraRayBatch + 1> first;
    std::vector<CameraImportance::JoinRequest> requests;
    std::vector<std::optional<CameraConnection>> connections;
    std::vector<FilmSplat> path_splats;
  };
  std::optional<AovRecorder> m_aovs;
  Vec2d m_centre;
  double m_bin_scale2 = 0;  // (survival bins per pixel of radius)^2
};

TileRect tile_rect(size_t tile, int width, int height) {
  const size_t tiles_x = size_t((width + kTileSize - 1) / kTileSize);
  const int x0 = int(tile % tiles_x) * kTileSize, y0 = int(tile / tiles_x) * kTileSize;
  return {x0, y0, std::min(width, x0 + kTileSize), std::min(height, y0 + kTileSize)};
}

uint64_t remaining_tile_passes(const RenderState& state) {
  uint64_t passes = 0;
  for (const uint32_t done : state.tile_samples)
    passes += (state.range.count() - done + kPassSamples - 1) / kPassSamples;
  return passes;
}

bool stop_requested(const RenderControl& control) {
  return control.stop && control.stop->load(std::memory_order_relaxed);
}

}  // namespace

RenderStats& RenderStats::operator+=(const RenderStats& other) {
  render_s += other.render_s;
  camera_samples += other.camera_samples;
  camera_rays_passed += other.camera_rays_passed;
  camera_joins += other.camera_joins;
  camera_joins_passed += other.camera_joins_passed;
  scene_rays += other.scene_rays;
  nonfinite_samples += other.nonfinite_samples;
  out_of_range_samples += other.out_of_range_samples;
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

const char* integrator_name(Integrator integrator) {
  switch (integrator) {
    case Integrator::Light:
      return "light";
    case Integrator::Bdpt:
      return "bdpt";
    case Integrator::Path:
      break;
  }
  return "path";
}

int tile_count(int width, int height) {
  return ((width + kTileSize - 1) / kTileSize) * ((height + kTileSize - 1) / kTileSize);
}

bool RenderState::complete() const { return min_tile_samples() == range.count(); }
uint32_t RenderState::min_tile_samples() const { return *std::min_element(tile_samples.begin(), tile_samples.end()); }
uint32_t RenderState::max_tile_samples() const { return *std::max_element(tile_samples.begin(), tile_samples.end()); }

RenderState make_render_state(const RenderSettings& settings, SampleRange range) {
  validate(settings);
  if (!(range.begin < range.end && range.end <= uint32_t(settings.spp)))
    throw InputError::for_option("--spp", "sample range [" + std::to_string(range.begin) + ", " +
                                              std::to_string(range.end) + ") is empty or beyond " +
                                              std::to_string(settings.spp) + " samples per pixel");
  return {range, Film(settings.width, settings.height, filter_of(settings), AovLayout(settings.aovs)),
          std::vector<uint32_t>(size_t(tile_count(settings.width, settings.height)), 0u), RenderStats{}};
}

void render_passes(const Accel& accel, const Camera& camera, const RenderSettings& settings, RenderState& state,
                   const RenderControl& control, const RealisticCamera* aov_lens) {
  validate(settings);
  LR_CHECK(state.film.width() == settings.width && state.film.height() == settings.height);
  LR_CHECK(state.tile_samples.size() == size_t(tile_count(settings.width, settings.height)));
  const auto start = Clock::now();
  const double render_s_before = state.stats.render_s;
  LR_CHECK(state.film.aovs().selection() == settings.aovs);
  if (settings.aovs.pinhole_camera && !aov_lens && !std::holds_alternative<RealisticCamera>(camera))
    throw InputError::for_option("--aov-camera", "pinhole needs a real lens to match");
  const TileRenderer renderer(accel, camera, settings, state.film.aovs(), aov_lens);
  // Box tiles own disjoint pixels; Gaussian tiles overlap by the filter margin, and light
  // tracing splats anywhere.
  const bool overlapping = settings.filter != PixelFilter::Box;
  std::mutex merge_mutex;
  const uint64_t tile_passes = remaining_tile_passes(state);
  ProgressBar progress("render", tile_passes, settings.quiet);
  std::atomic<uint64_t> tile_passes_done{0};
  std::vector<RenderStats> counters(state.tile_samples.size());  // per tile: no shared cache lines

  auto tile_pass = [&](size_t tile) {
    uint32_t& done = state.tile_samples[tile];
    if (done == state.range.count() || stop_requested(control)) return;
    const FlushDenormalsScope flush_denormals;
    const uint32_t n = std::min(kPassSamples, state.range.count() - done);
    const TileRect rect = tile_rect(tile, settings.width, settings.height);
    FilmTile film_tile = state.film.make_tile(rect.x0, rect.y0, rect.x1, rect.y1);
    std::vector<FilmSplat> splats;
    renderer.render(rect, {state.range.begin + done, state.range.begin + done + n}, film_tile, splats, counters[tile]);
    if (overlapping || settings.integrator != Integrator::Path) {
      // The sums are exact, so the order in which tiles and splats arrive changes no bit.
      const std::lock_guard lock(merge_mutex);
      state.film.merge_tile(film_tile);
      for (const FilmSplat& splat : splats) state.film.add_splat(splat.raster, splat.value);
    } else {
      state.film.merge_tile(film_tile);
    }
    done += n;
    progress.advance();
    if (control.progress) control.progress(double(tile_passes_done.fetch_add(1) + 1) / double(tile_passes));
  };

  tbb::task_arena arena(settings.threads > 0 ? settings.threads : tbb::task_arena::automatic);
  auto last_checkpoint = start;
  while (!state.complete() && !stop_requested(control)) {
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<size_t>(0, state.tile_samples.size(), 1),
                        [&](const tbb::blocked_range<size_t>& r) {
                          for (size_t t = r.begin(); t != r.end(); ++t) tile_pass(t);
                        });
    });
    for (RenderStats& c : counters) {
      state.stats += c;
      c = {};
    }
    state.stats.render_s = render_s_before + seconds_since(start);
    if (control.checkpoint && !state.complete() && seconds_since(last_checkpoint) >= control.checkpoint_interval_s) {
      control.checkpoint(state);
      last_checkpoint = Clock::now();
    }
  }
  progress.finish();
}

RenderResult render_image(const Accel& accel, const Camera& camera, const RenderSettings& settings) {
  RenderState state = make_render_state(settings, {0, uint32_t(settings.spp)});
  render_passes(accel, camera, settings, state, {});
  return {state.film.develop(), state.film.develop_aovs(), state.stats};
}

}  // namespace lr
