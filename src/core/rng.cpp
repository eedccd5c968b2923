#include "core/rng.h"

namespace lr {

Pcg32::Pcg32(uint64_t seed, uint64_t stream) : m_inc((stream << 1u) | 1u) {
  next_u32();
  m_state += seed;
  next_u32();
}

uint32_t Pcg32::next_u32() {
  const uint64_t old = m_state;
  m_state = old * 6364136223846793005ULL + m_inc;
  const auto xorshifted = uint32_t(((old >> 18u) ^ old) >> 27u);
  const auto rot = uint32_t(old >> 59u);
  return (xorshifted >> rot) | (xorshifted << ((-rot) & 31));
}

uint32_t reverse_bits_u32_portable(uint32_t v) {
  v = ((v >> 1) & 0x55555555u) | ((v & 0x55555555u) << 1);
  v = ((v >> 2) & 0x33333333u) | ((v & 0x33333333u) << 2);
  v = ((v >> 4) & 0x0f0f0f0fu) | ((v & 0x0f0f0f0fu) << 4);
  v = ((v >> 8) & 0x00ff00ffu) | ((v & 0x00ff00ffu) << 8);
  return (v >> 16) | (v << 16);
}

uint32_t nested_uniform_scramble(uint32_t v, uint32_t seed) {
  return reverse_bits_u32(sobol_detail::scramble_reversed(reverse_bits_u32(v), seed));
}

uint32_t sobol_u32(uint32_t index, int dimension) {
  if (dimension == 0) return reverse_bits_u32(index);
  return reverse_bits_u32(sobol_detail::sobol_dimension1_reversed(index));
}

}  // namespace lr
