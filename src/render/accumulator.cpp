#include "render/accumulator.h"

#include "core/error.h"

namespace lr {

double FixedSum::to_double() const { return double(m_units) * 0x1p-64; }

FixedSum FixedSum::from_words(uint64_t low, int64_t high) {
  FixedSum s;
  s.m_units = (__int128(high) << 64) | __int128(low);
  return s;
}

Rgb PixelSums::mean() const {
  const double w = weight.to_double();
  if (!(w > 0)) return {0, 0, 0};
  return {float(r.to_double() / w), float(g.to_double() / w), float(b.to_double() / w)};
}

Accumulator::Accumulator(int width, int height, int aov_slots)
    : m_width(width),
      m_height(height),
      m_aov_slots(aov_slots),
      m_pixels(size_t(width) * size_t(height)),
      m_aovs(m_pixels.size() * size_t(aov_slots)) {
  LR_CHECK(width > 0 && height > 0 && aov_slots >= 0);
}

void Accumulator::add(const Accumulator& other) {
  LR_CHECK(other.m_width == m_width && other.m_height == m_height && other.m_aov_slots == m_aov_slots);
  for (size_t i = 0; i < m_pixels.size(); ++i) m_pixels[i] += other.m_pixels[i];
  for (size_t i = 0; i < m_aovs.size(); ++i) m_aovs[i] += other.m_aovs[i];
}

ImageRgb Accumulator::develop() const {
  ImageRgb image(m_width, m_height);
  for (size_t i = 0; i < m_pixels.size(); ++i) image.pixels[i] = m_pixels[i].mean();
  return image;
}

}  // namespace lr
