// Deterministic random numbers. Render samples are keyed on (seed, pixel, sample index,
// dimension), never on the thread, so an image is bit-identical for any thread count
// (../shared/DESIGN.md §2).
#pragma once
#include <cstdint>

#include "core/vec.h"

namespace lr {

// 64-bit finaliser of SplitMix64: a bijective mix with full avalanche.
constexpr uint64_t mix_bits(uint64_t v) {
  v ^= v >> 31;
  v *= 0x7fb5d329728ea185ULL;
  v ^= v >> 27;
  v *= 0x81dadef4bc2dd44dULL;
  v ^= v >> 33;
  return v;
}
constexpr uint64_t hash_combine(uint64_t a, uint64_t b) { return mix_bits(a ^ (b + 0x9e3779b97f4a7c15ULL + (a << 6) + (a >> 2))); }

// [0,1) from 32 random bits, never rounding up to 1.
inline float bits_to_unit_float(uint32_t bits) { return float(bits >> 8) * 0x1p-24f; }
inline double bits_to_unit_double(uint64_t bits) { return double(bits >> 11) * 0x1p-53; }

// PCG32 (O'Neill 2014) for sequential streams: table building, tests.
class Pcg32 {
 public:
  explicit Pcg32(uint64_t seed, uint64_t stream = 0x14057b7ef767814fULL);
  uint32_t next_u32();
  float next_float() { return bits_to_unit_float(next_u32()); }
  double next_double() { return bits_to_unit_double((uint64_t(next_u32()) << 32) | next_u32()); }

 private:
  uint64_t m_state = 0;
  uint64_t m_inc = 0;
};

// Owen-scrambled, shuffled Sobol points (Burley 2020, "Practical Hash-based Owen
// Scrambling"). Each call to get_2d() draws the next 2D dimension pair: for a fixed pixel
// and dimension the spp samples form a scrambled (0,2)-sequence, and dimension pairs are
// decorrelated by independent index shuffles.
class Sampler {
 public:
  Sampler(uint64_t seed, uint64_t pixel_index, uint32_t sample_index);
  float get_1d();
  Vec2f get_2d();
  Vec2d get_2d_double();
  // A pair from a reserved dimension, outside the sequence get_2d walks through, so that
  // drawing it (or not) leaves every other dimension unchanged. Stratified over the sample
  // indices like any other dimension.
  Vec2d get_2d_double_reserved(uint32_t dimension) const;
  // Its first coordinate alone (the spectral camera's wavelength), for half the hashing.
  double get_1d_double_reserved(uint32_t dimension) const;
  // The spectral camera's wavelength (issue 9).
  static constexpr uint32_t kWavelengthDimension = 0x80000000u;

 private:
  struct Bits {
    uint32_t x, y;  // the pair as 32-bit fractions
    uint64_t key;   // the dimension's hash
  };
  Bits next_bits() { return bits_at(m_dimension++); }
  Bits bits_at(uint32_t dimension) const;
  Vec2d to_unit_doubles(const Bits& b) const;
  uint32_t shuffled_index(uint64_t key) const;  // the sample index, shuffled per dimension
  static uint32_t first_coordinate_bits(uint32_t shuffled, uint64_t key);  // Bits::x
  static double to_unit_double(uint32_t bits, uint32_t low);

  uint64_t m_pixel_key;
  uint32_t m_sample_index;
  uint32_t m_reversed_index;  // reverse_bits_u32(m_sample_index)
  uint32_t m_dimension = 0;
};

uint32_t reverse_bits_u32(uint32_t v);
// Hash-based nested uniform scramble: reverse, permute with a hash whose bits only depend
// on lower bits (Laine-Karras, constants by Vegdahl), reverse back.
uint32_t nested_uniform_scramble(uint32_t v, uint32_t seed);
// Sobol dimensions 0 and 1 (together a (0,2)-sequence in base 2), as 32-bit fractions.
uint32_t sobol_u32(uint32_t index, int dimension);

}  // namespace lr
