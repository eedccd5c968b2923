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

namespace {

// Sobol dimension 1 is linear over GF(2): x(index) = XOR of direction numbers v_k for the set
// bits k of index, with v_0 = 2^31 and v_k = v_{k-1} ^ (v_{k-1} >> 1). Tabulating the XOR of
// each byte's direction numbers turns the 32-step loop into four lookups. `reversed` holds
// the same XORs bit-reversed, for the sampler, which works on bit-reversed values.
struct SobolDimension1Table {
  uint32_t byte_xor[4][256];
  uint32_t reversed[4][256];
  constexpr SobolDimension1Table() : byte_xor{}, reversed{} {
    uint32_t direction[32] = {};
    direction[0] = 0x80000000u;
    for (int k = 1; k < 32; ++k) direction[k] = direction[k - 1] ^ (direction[k - 1] >> 1);
    for (int byte = 0; byte < 4; ++byte)
      for (uint32_t bits = 0; bits < 256; ++bits) {
        uint32_t x = 0;
        for (int j = 0; j < 8; ++j)
          if (bits & (1u << j)) x ^= direction[byte * 8 + j];
        byte_xor[byte][bits] = x;
        uint32_t r = 0;
        for (int j = 0; j < 32; ++j)
          if (x & (1u << j)) r |= 1u << (31 - j);
        reversed[byte][bits] = r;
      }
  }
};
constexpr SobolDimension1Table kSobolDimension1;

uint32_t sobol_dimension1(const uint32_t (&t)[4][256], uint32_t index) {
  return t[0][index & 0xffu] ^ t[1][(index >> 8) & 0xffu] ^ t[2][(index >> 16) & 0xffu] ^ t[3][index >> 24];
}

// The hashed permutation inside nested_uniform_scramble, on a bit-reversed value.
uint32_t scramble_reversed(uint32_t v, uint32_t seed) {
  v ^= v * 0x3d20adeau;
  v += seed;
  v *= (seed >> 16) | 1u;
  v ^= v * 0x05526c56u;
  v ^= v * 0x53a22864u;
  return v;
}

}  // namespace

uint32_t nested_uniform_scramble(uint32_t v, uint32_t seed) {
  return reverse_bits_u32(scramble_reversed(reverse_bits_u32(v), seed));
}

uint32_t sobol_u32(uint32_t index, int dimension) {
  if (dimension == 0) return reverse_bits_u32(index);
  return sobol_dimension1(kSobolDimension1.byte_xor, index);
}

Sampler::Sampler(uint64_t seed, uint64_t pixel_index, uint32_t sample_index)
    : m_pixel_key(hash_combine(mix_bits(seed), pixel_index)),
      m_sample_index(sample_index),
      m_reversed_index(reverse_bits_u32(sample_index)) {}

// With S(v, k) = reverse(P_k(reverse(v))) the nested uniform scramble (P_k: the hashed
// permutation) and the first Sobol dimension itself a bit reversal, the scrambled point
//   shuffled = S(index, k_s),  x = S(sobol_0(shuffled), k_x),  y = S(sobol_1(shuffled), k_y)
// simplifies to x = reverse(P_kx(shuffled)) and y = reverse(P_ky(reverse(sobol_1(shuffled)))),
// with reverse(sobol_1) tabulated: three bit reversals per pair instead of eight.
Sampler::Bits Sampler::bits_at(uint32_t dimension) const {
  const uint64_t key = hash_combine(m_pixel_key, dimension);
  const uint32_t shuffled = shuffled_index(key);
  return {first_coordinate_bits(shuffled, key),
          reverse_bits_u32(scramble_reversed(sobol_dimension1(kSobolDimension1.reversed, shuffled),
                                             uint32_t(mix_bits(key) >> 32))),
          key};
}

uint32_t Sampler::shuffled_index(uint64_t key) const {
  return reverse_bits_u32(scramble_reversed(m_reversed_index, uint32_t(key)));
}

uint32_t Sampler::first_coordinate_bits(uint32_t shuffled, uint64_t key) {
  return reverse_bits_u32(scramble_reversed(shuffled, uint32_t(key >> 32)));
}

Vec2d Sampler::get_2d_double() { return to_unit_doubles(next_bits()); }

Vec2d Sampler::get_2d_double_reserved(uint32_t dimension) const { return to_unit_doubles(bits_at(dimension)); }

double Sampler::get_1d_double_reserved(uint32_t dimension) const {
  const uint64_t key = hash_combine(m_pixel_key, dimension);
  return to_unit_double(first_coordinate_bits(shuffled_index(key), key), uint32_t(mix_bits(key ^ m_sample_index)));
}

// Scrambling randomises the digits below 2^-32; a hashed sub-ulp jitter (`low`) keeps the
// doubles off a 2^-32 grid (matters for fine pupil tables).
double Sampler::to_unit_double(uint32_t bits, uint32_t low) {
  constexpr double one_minus_epsilon = 0x1.fffffffffffffp-1;
  return std::min((double(bits) + double(low) * 0x1p-32) * 0x1p-32, one_minus_epsilon);
}

Vec2d Sampler::to_unit_doubles(const Bits& b) const {
  const uint64_t low = mix_bits(b.key ^ m_sample_index);
  return {to_unit_double(b.x, uint32_t(low)), to_unit_double(b.y, uint32_t(low >> 32))};
}

// Floats keep the top 24 of the 32 scrambled bits (round down, so never 1).
Vec2f Sampler::get_2d() {
  const Bits b = next_bits();
  return {bits_to_unit_float(b.x), bits_to_unit_float(b.y)};
}

float Sampler::get_1d() { return get_2d().x; }

}  // namespace lr
