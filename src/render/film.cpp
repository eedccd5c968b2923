#include "render/film.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace lr {

namespace {

// Calls add(x, y, w) for every pixel (x, y) of [x_lo, x_hi] x [y_lo, y_hi] whose centre lies
// within the radius of `raster`, w the truncated Gaussian's weight there (film.h).
template <class Add>
void for_each_gaussian_weight(Vec2d raster, const FilterSettings& f, float inv_two_sigma2, float offset, int x_lo,
                              int x_hi, int y_lo, int y_hi, Add add) {
  const float r = f.radius_px;
  const int px0 = std::max(x_lo, int(std::ceil(raster.x - 0.5 - r)));
  const int px1 = std::min(x_hi, int(std::floor(raster.x - 0.5 + r)));
  const int py0 = std::max(y_lo, int(std::ceil(raster.y - 0.5 - r)));
  const int py1 = std::min(y_hi, int(std::floor(raster.y - 0.5 + r)));
  for (int y = py0; y <= py1; ++y) {
    const float dy = float(double(y) + 0.5 - raster.y);
    for (int x = px0; x <= px1; ++x) {
      const float dx = float(double(x) + 0.5 - raster.x);
      const float d2 = dx * dx + dy * dy;
      if (d2 >= r * r) continue;
      add(x, y, std::exp(-d2 * inv_two_sigma2) - offset);
    }
  }
}

}  // namespace

FilmTile::FilmTile(int x0, int y0, int x1, int y1, int image_width, int image_height, const FilterSettings& filter,
                   const AovLayout* aovs)
    : m_filter(filter), m_aovs(aovs && aovs->slots() > 0 ? aovs : nullptr) {
  int margin = 0;
  if (filter.filter == PixelFilter::Gaussian) {
    // A sample at most radius_px from a pixel centre; pixel centres at i + 0.5.
    margin = int(std::ceil(filter.radius_px));
    m_inv_two_sigma2 = 1.0f / (2.0f * filter.sigma_px * filter.sigma_px);
    m_gauss_offset = std::exp(-filter.radius_px * filter.radius_px * m_inv_two_sigma2);
  }
  m_bx0 = std::max(0, x0 - margin);
  m_by0 = std::max(0, y0 - margin);
  m_bx1 = std::min(image_width, x1 + margin);
  m_by1 = std::min(image_height, y1 + margin);
  m_sums.resize(size_t(m_bx1 - m_bx0) * size_t(m_by1 - m_by0));
  if (m_aovs) m_aov_sums.resize(m_sums.size() * size_t(m_aovs->slots()));
}

void FilmTile::add_sample(Vec2d raster, Rgb value) {
  const int stride = m_bx1 - m_bx0;
  if (m_filter.filter == PixelFilter::Box) {
    const int x = std::clamp(int(std::floor(raster.x)), m_bx0, m_bx1 - 1);
    const int y = std::clamp(int(std::floor(raster.y)), m_by0, m_by1 - 1);
    m_sums[size_t(y - m_by0) * size_t(stride) + size_t(x - m_bx0)].add_unit_weight(value);
    return;
  }
  for_each_gaussian_weight(raster, m_filter, m_inv_two_sigma2, m_gauss_offset, m_bx0, m_bx1 - 1, m_by0, m_by1 - 1,
                           [&](int x, int y, float w) {
                             m_sums[size_t(y - m_by0) * size_t(stride) + size_t(x - m_bx0)].add(value, w);
                           });
}

void FilmTile::add_aov_sample(Vec2d raster, const float* slot_values) {
  const int stride = m_bx1 - m_bx0, slots = m_aovs->slots();
  auto slots_at = [&](int x, int y) { return m_aov_sums.data() + (size_t(y - m_by0) * size_t(stride) + size_t(x - m_bx0)) * size_t(slots); };
  const int box_x = std::clamp(int(std::floor(raster.x)), m_bx0, m_bx1 - 1);
  const int box_y = std::clamp(int(std::floor(raster.y)), m_by0, m_by1 - 1);
  // The pixel the sample lies in counts it (AovLayout::Kind::Count), whatever the filter.
  FixedSum* own = slots_at(box_x, box_y);
  for (int s = 0; s < slots; ++s)
    if (m_aovs->kind(s) == AovLayout::Kind::Count) own[s].add(slot_values[s]);
  auto add_weighted = [&](FixedSum* sums, float w) {
    for (int s = 0; s < slots; ++s) {
      const AovLayout::Kind kind = m_aovs->kind(s);
      if (kind == AovLayout::Kind::Weighted) sums[s].add(slot_values[s] * w);
      else if (kind == AovLayout::Kind::SquaredWeight) sums[s].add(slot_values[s] * w * w);
    }
  };
  if (m_filter.filter == PixelFilter::Box) {
    add_weighted(own, 1.0f);
    return;
  }
  for_each_gaussian_weight(raster, m_filter, m_inv_two_sigma2, m_gauss_offset, m_bx0, m_bx1 - 1, m_by0, m_by1 - 1,
                           [&](int x, int y, float w) { add_weighted(slots_at(x, y), w); });
}

Film::Film(int width, int height, const FilterSettings& filter, const AovLayout& aovs)
    : m_filter(filter), m_aovs(aovs), m_sums(width, height, aovs.slots()) {
  LR_CHECK(filter.filter == PixelFilter::Box || (filter.radius_px > 0 && filter.sigma_px > 0));
}

int Film::footprint_px() const {
  if (m_filter.filter == PixelFilter::Box) return 1;
  const int side = 2 * int(std::ceil(m_filter.radius_px)) + 1;
  return side * side;
}

FilmTile Film::make_tile(int x0, int y0, int x1, int y1) const {
  return FilmTile(x0, y0, x1, y1, width(), height(), m_filter, &m_aovs);
}

void Film::add_splat(Vec2d raster, Rgb value) {
  const int w = width(), h = height();
  if (m_filter.filter == PixelFilter::Box) {
    const int x = std::clamp(int(std::floor(raster.x)), 0, w - 1), y = std::clamp(int(std::floor(raster.y)), 0, h - 1);
    m_sums.at(x, y).add_splat(value);
    return;
  }
  const float inv_two_sigma2 = 1.0f / (2.0f * m_filter.sigma_px * m_filter.sigma_px);
  const float offset = std::exp(-m_filter.radius_px * m_filter.radius_px * inv_two_sigma2);
  for_each_gaussian_weight(raster, m_filter, inv_two_sigma2, offset, 0, w - 1, 0, h - 1,
                           [&](int x, int y, float weight) { m_sums.at(x, y).add_splat(value * weight); });
}

void Film::merge_tile(const FilmTile& tile) {
  const int stride = tile.m_bx1 - tile.m_bx0;
  for (int y = tile.m_by0; y < tile.m_by1; ++y)
    for (int x = tile.m_bx0; x < tile.m_bx1; ++x) {
      const size_t src = size_t(y - tile.m_by0) * size_t(stride) + size_t(x - tile.m_bx0);
      m_sums.at(x, y) += tile.m_sums[src];
    }
  if (!tile.m_aovs) return;
  const size_t slots = size_t(tile.m_aovs->slots());
  for (int y = tile.m_by0; y < tile.m_by1; ++y)
    for (int x = tile.m_bx0; x < tile.m_bx1; ++x) {
      const size_t src = size_t(y - tile.m_by0) * size_t(stride) + size_t(x - tile.m_bx0);
      const std::span<FixedSum> dst = m_sums.aov_slots_of(size_t(y) * size_t(width()) + size_t(x));
      for (size_t s = 0; s < slots; ++s) dst[s] += tile.m_aov_sums[src * slots + s];
    }
}

}  // namespace lr
