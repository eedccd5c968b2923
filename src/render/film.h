// Film: accumulation of camera samples with a reconstruction filter, in exact fixed-point
// sums (accumulator.h).
//  - Box (default): a sample counts in the pixel it falls in, with weight 1.
//  - Gaussian: a sample is splatted to every pixel whose centre lies within the radius,
//    weight exp(-d^2 / 2 sigma^2) - exp(-r^2 / 2 sigma^2) (truncated, shifted to 0 at r).
// Pixel value = sum(w L) / sum(w). A camera sample that died in the lens is added as zero
// (it still has weight); a non-finite sample is dropped by the caller and not added at all.
//
// Determinism: samples go into a FilmTile, which owns a rectangle of pixels (plus the
// filter's margin), and tiles are merged into the Film. The sums are exact integers, so
// neither the order of samples in a tile nor the order of merges changes a bit: one render,
// a resumed render and shards merged afterwards hold the same sums.
#pragma once
#include <vector>

#include "core/image.h"
#include "core/vec.h"
#include "render/accumulator.h"
#include "render/aov.h"

namespace lr {

enum class PixelFilter { Box, Gaussian };

struct FilterSettings {
  PixelFilter filter = PixelFilter::Box;
  float radius_px = 1.5f;
  float sigma_px = 0.5f;
};

class FilmTile {
 public:
  // Pixels [x0, x1) x [y0, y1) receive this tile's samples; the buffer is widened by the
  // filter radius and clipped to the image.
  FilmTile(int x0, int y0, int x1, int y1, int image_width, int image_height, const FilterSettings& filter,
           const AovLayout* aovs = nullptr);
  // raster: continuous pixel coordinates of the sample; it must lie in the tile's own pixels.
  // Every component of value must be finite and below FixedSum::kMaxSampleValue in magnitude.
  void add_sample(Vec2d raster, Rgb value);
  // The AOV slot values of a sample (render/aov.h; aovs->slots() values, each finite and
  // below kMaxSampleValue in magnitude) into the AOV sums, with the filter's weights.
  void add_aov_sample(Vec2d raster, const float* slot_values);

 private:
  friend class Film;
  FilterSettings m_filter;
  const AovLayout* m_aovs = nullptr;  // null: no AOVs
  std::vector<FixedSum> m_aov_sums;   // m_aovs->slots() per buffer pixel
  float m_gauss_offset = 0;  // exp(-r^2 / 2 sigma^2)
  float m_inv_two_sigma2 = 0;
  int m_bx0, m_by0, m_bx1, m_by1;  // buffer bounds (pixels)
  std::vector<PixelSums> m_sums;
};

class Film {
 public:
  Film(int width, int height, const FilterSettings& filter, const AovLayout& aovs = {});
  FilmTile make_tile(int x0, int y0, int x1, int y1) const;
  // Any order; not safe to call concurrently for tiles whose buffers overlap.
  void merge_tile(const FilmTile& tile);
  // A light-tracing splat (render/light_tracer.h) at any raster position: value times the
  // filter's weight into the value sums of every pixel the filter reaches, no weight (the
  // pixels' weights come from their own samples, added with value 0). Any order; not safe
  // to call concurrently.
  void add_splat(Vec2d raster, Rgb value);
  ImageRgb develop() const { return m_sums.develop(); }
  int width() const { return m_sums.width(); }
  int height() const { return m_sums.height(); }
  const FilterSettings& filter() const { return m_filter; }
  const AovLayout& aovs() const { return m_aovs; }
  AovImage develop_aovs() const { return lr::develop_aovs(m_sums, m_aovs); }
  // Samples from any pixel reach at most this many pixels (the filter's footprint).
  int footprint_px() const;
  Accumulator& sums() { return m_sums; }
  const Accumulator& sums() const { return m_sums; }

 private:
  FilterSettings m_filter;
  AovLayout m_aovs;
  Accumulator m_sums;
};

}  // namespace lr
