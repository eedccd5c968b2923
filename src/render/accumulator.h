// Exact, order-free accumulation of film samples (docs/distributed.md).
//
// A render's pixel sums must come out the same bits whether its samples were summed in one
// process, in N shards merged afterwards, or across an interrupt and a resume. Floating-point
// addition is not associative, so instead every sum is kept in fixed point: an integer number
// of 2^-64 units in a signed 128-bit integer (63 integer bits, 64 fraction bits). Integer
// addition is associative and commutative, so the sums do not depend on the order of samples,
// tiles, passes, threads or shards, and neither does the developed image.
//
// Resolution and range: a sample value v (float, 24 significant bits) converts exactly when
// |v| >= 2^-41 (4.5e-13); smaller values are rounded toward zero to a multiple of 2^-64 (5.4e-20).
// The renderer drops samples with a component of magnitude >= kMaxSampleValue = 2^38
// (2.7e11; counted as out_of_range_samples, like non-finite ones) and allows at most
// kMaxContributions = 2^25 weighted samples per pixel (spp times the filter footprint), so every
// sum stays below 2^63 in magnitude: there is no overflow, by construction, to detect later.
#pragma once
#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

#include "core/image.h"

namespace lr {

class FixedSum {
 public:
  static constexpr int kFractionBits = 64;
  static constexpr float kMaxSampleValue = 0x1p38f;
  static constexpr uint64_t kMaxContributions = uint64_t(1) << 25;

  // Adds v (|v| < kMaxSampleValue) rounded toward zero to a multiple of 2^-64 (exact for |v| >= 2^-41).
  void add(float v) { m_units += to_units(v); }
  void add_one() { m_units += kOne; }
  FixedSum& operator+=(const FixedSum& other) {
    m_units += other.m_units;
    return *this;
  }
  friend bool operator==(const FixedSum&, const FixedSum&) = default;
  // The sum, correctly rounded to double.
  double to_double() const;

  // Two's complement words, for files: value = high * 2^64 + low units of 2^-64.
  uint64_t low_word() const { return uint64_t(m_units); }
  int64_t high_word() const { return int64_t(m_units >> 64); }
  static FixedSum from_words(uint64_t low, int64_t high);

 private:
  static constexpr __int128 kOne = __int128(1) << kFractionBits;
  // |v| 2^64 rounded toward zero, with v's sign, without branches: the whole part of |v|, then
  // its fraction (|v| - floor(|v|) is exact, and times 2^64 it is below 2^64).
  static __int128 to_units(float v) {
    const double magnitude = std::abs(double(v));
    const double whole = std::floor(magnitude);
    const auto fraction = uint64_t((magnitude - whole) * 0x1p64);
    const __int128 units = (__int128(uint64_t(whole)) << kFractionBits) | __int128(fraction);
    return std::signbit(v) ? -units : units;
  }
  __int128 m_units = 0;
};

// A pixel's sums: sum(w L) per channel and sum(w), w the filter weight of each sample.
struct PixelSums {
  FixedSum r, g, b, weight;
  void add(Rgb value, float w) {
    r.add(value.x * w);
    g.add(value.y * w);
    b.add(value.z * w);
    weight.add(w);
  }
  // Box filter: weight 1, no product to round.
  void add_unit_weight(Rgb value) {
    r.add(value.x);
    g.add(value.y);
    b.add(value.z);
    weight.add_one();
  }
  // A light-tracing splat: value only; the pixel's weight comes from its own samples.
  void add_splat(Rgb value) {
    r.add(value.x);
    g.add(value.y);
    b.add(value.z);
  }
  PixelSums& operator+=(const PixelSums& o) {
    r += o.r;
    g += o.g;
    b += o.b;
    weight += o.weight;
    return *this;
  }
  friend bool operator==(const PixelSums&, const PixelSums&) = default;
  // sum(w L) / sum(w) per channel (0 without weight), divided in double, rounded once to float.
  Rgb mean() const;
};

// The sums of a whole image, row-major, top row first, and beside them `aov_slots` more
// sums per pixel for the AOVs (render/aov.h), kept and merged the same way.
class Accumulator {
 public:
  Accumulator() = default;
  Accumulator(int width, int height, int aov_slots = 0);
  int width() const { return m_width; }
  int height() const { return m_height; }
  int aov_slots() const { return m_aov_slots; }
  std::span<PixelSums> pixels() { return m_pixels; }
  std::span<const PixelSums> pixels() const { return m_pixels; }
  PixelSums& at(int x, int y) { return m_pixels[size_t(y) * size_t(m_width) + size_t(x)]; }
  // The AOV sums of pixel i (row-major index).
  std::span<FixedSum> aov_slots_of(size_t i) { return {m_aovs.data() + i * size_t(m_aov_slots), size_t(m_aov_slots)}; }
  std::span<const FixedSum> aov_slots_of(size_t i) const {
    return {m_aovs.data() + i * size_t(m_aov_slots), size_t(m_aov_slots)};
  }
  // Adds the sums of another sample set of the same image (another shard): exact.
  void add(const Accumulator& other);
  ImageRgb develop() const;
  friend bool operator==(const Accumulator&, const Accumulator&) = default;

 private:
  int m_width = 0, m_height = 0, m_aov_slots = 0;
  std::vector<PixelSums> m_pixels;
  std::vector<FixedSum> m_aovs;  // m_aov_slots per pixel
};

}  // namespace lr
