#include "core/rng.h"

#include <algorithm>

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

uint32_t reverse_bits_u32(uint32_t v) {
  v = ((v >> 1) & 0x55555555u) | ((v & 0x55555555u) << 1);
  v = ((v >> 2) & 0x33333333u) | ((v & 0x33333333u) << 2);
  v = ((v >> 4) & 0x0f0f0f0fu) | ((v & 0x0f0f0f0fu) << 4);
  v = ((v >> 8) & 0x00ff00ffu) | ((v & 0x00ff00ffu) << 8);
  return (v >> 16) | (v << 16);
}

// Hash-based nested uniform scramble: reverse, permute with a hash whose bits only
// depend on lower bits (Laine-Karras, constants by Vegdahl), reverse back.
uint32_t nested_uniform_scramble(uint32_t v, uint32_t seed) {
  v = reverse_bits_u32(v);
  v ^= v * 0x3d20adeau;
  v += seed;
  v *= (seed >> 16) | 1u;
  v ^= v * 0x05526c56u;
  v ^= v * 0x53a22864u;
  return reverse_bits_u32(v);
}

namespace {

// Sobol dimension 1 is linear over GF(2): x(index) = XOR of direction numbers v_k for the set
// bits k of index, with v_0 = 2^31 and v_k = v_{k-1} ^ (v_{k-1} >> 1). Tabulating the XOR of
// each byte's direction numbers turns the 32-step loop into four lookups.
struct SobolDimension1Table {
  uint32_t byte_xor[4][256];
  constexpr SobolDimension1Table() : byte_xor{} {
    uint32_t direction[32] = {};
    direction[0] = 0x80000000u;
    for (int k = 1; k < 32; ++k) direction[k] = direction[k - 1] ^ (direction[k - 1] >> 1);
    for (int byte = 0; byte < 4; ++byte)
      for (uint32_t bits = 0; bits < 256; ++bits) {
        uint32_t x = 0;
        for (int j = 0; j < 8; ++j)
          if (bits & (1u << j)) x ^= direction[byte * 8 + j];
        byte_xor[byte][bits] = x;
      }
  }
};
constexpr SobolDimension1Table kSobolDimension1;

}  // namespace

uint32_t sobol_u32(uint32_t index, int dimension) {
  if (dimension == 0) return reverse_bits_u32(index);
  const auto& t = kSobolDimension1.byte_xor;
  return t[0][index & 0xffu] ^ t[1][(index >> 8) & 0xffu] ^ t[2][(index >> 16) & 0xffu] ^ t[3][index >> 24];
}

Sampler::Sampler(uint64_t seed, uint64_t pixel_index, uint32_t sample_index)
    : m_pixel_key(hash_combine(mix_bits(seed), pixel_index)), m_sample_index(sample_index) {}

Vec2d Sampler::get_2d_double() {
  const uint64_t key = hash_combine(m_pixel_key, m_dimension++);
  const uint32_t shuffled = nested_uniform_scramble(m_sample_index, uint32_t(key));
  const uint32_t x = nested_uniform_scramble(sobol_u32(shuffled, 0), uint32_t(key >> 32));
  const uint32_t y = nested_uniform_scramble(sobol_u32(shuffled, 1), uint32_t(mix_bits(key) >> 32));
  // Scrambling randomises the digits below 2^-32; add a hashed sub-ulp jitter so the
  // doubles are not restricted to a 2^-32 grid (matters for fine pupil tables).
  const uint64_t low = mix_bits(key ^ m_sample_index);
  constexpr double one_minus_epsilon = 0x1.fffffffffffffp-1;
  return {std::min((double(x) + double(low & 0xffffffffu) * 0x1p-32) * 0x1p-32, one_minus_epsilon),
          std::min((double(y) + double(low >> 32) * 0x1p-32) * 0x1p-32, one_minus_epsilon)};
}

Vec2f Sampler::get_2d() {
  const Vec2d u = get_2d_double();
  constexpr float one_minus_epsilon = 0x1.fffffep-1f;
  return {std::min(float(u.x), one_minus_epsilon), std::min(float(u.y), one_minus_epsilon)};
}

float Sampler::get_1d() { return get_2d().x; }

}  // namespace lr
