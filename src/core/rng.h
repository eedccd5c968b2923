// Deterministic random numbers. Render samples are keyed on (seed, pixel, sample index,
// dimension), never on the thread, so an image is bit-identical for any thread count
// (../shared/DESIGN.md §2).
#pragma once
#include <algorithm>
#include <cstdint>
#include <array>
#include <cstring>
#if defined(__GFNI__) && defined(__SSE2__) || defined(__AVX2__)
#include <immintrin.h>
#endif

#include "core/vec.h"

namespace lr {

// 64-bit finaliser of SplitMix64: a bijective mix with full avalanche.
// A template over uint64_t and vectors of it (lane by lane the same values).
template <class U>
constexpr U mix_bits_of(U v) {
  v ^= v >> 31;
  v *= 0x7fb5d329728ea185ULL;
  v ^= v >> 27;
  v *= 0x81dadef4bc2dd44dULL;
  v ^= v >> 33;
  return v;
}
constexpr uint64_t mix_bits(uint64_t v) { return mix_bits_of(v); }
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

uint32_t reverse_bits_u32_portable(uint32_t v);

// Reverses the 32 bits of v. The sampler reverses three times per 2D sample, so with GFNI
// (AVX-512-era x86) the bytes' bits reverse in one affine transform over GF(2) (the matrix
// 0x8040201008040201 maps bit i of each byte to bit 7 - i) and bswap reverses the bytes.
inline uint32_t reverse_bits_u32(uint32_t v) {
#if defined(__GFNI__) && defined(__SSE2__)
  const __m128i bytes_reversed =
      _mm_gf2p8affine_epi64_epi8(_mm_cvtsi32_si128(int(v)), _mm_set1_epi64x(0x8040201008040201LL), 0);
  return __builtin_bswap32(uint32_t(_mm_cvtsi128_si32(bytes_reversed)));
#else
  return reverse_bits_u32_portable(v);
#endif
}

namespace sobol_detail {

// Four 32-bit lanes (GCC/Clang vector extensions: SSE or NEON where the target has them, the
// same integer arithmetic lane by lane in any case). The sampler's functions below are
// templates over uint32_t and U32x4, so that the lanes compute exactly the scalar values.
using U32x4 = uint32_t __attribute__((vector_size(16)));

// reverse_bits_u32 lane by lane: with GFNI one affine transform reverses each byte's bits
// and one byte shuffle reverses each lane's bytes; elsewhere the portable steps.
template <class U>
inline U reverse_bits_lanes_portable(U v) {
  v = ((v >> 1) & 0x55555555u) | ((v & 0x55555555u) << 1);
  v = ((v >> 2) & 0x33333333u) | ((v & 0x33333333u) << 2);
  v = ((v >> 4) & 0x0f0f0f0fu) | ((v & 0x0f0f0f0fu) << 4);
  v = ((v >> 8) & 0x00ff00ffu) | ((v & 0x00ff00ffu) << 8);
  return (v >> 16) | (v << 16);
}
inline U32x4 reverse_bits_lanes(U32x4 v) {
#if defined(__GFNI__) && defined(__SSSE3__)
  const __m128i bytes_reversed =
      _mm_gf2p8affine_epi64_epi8(__m128i(v), _mm_set1_epi64x(0x8040201008040201LL), 0);
  return U32x4(_mm_shuffle_epi8(bytes_reversed, _mm_set_epi8(12, 13, 14, 15, 8, 9, 10, 11, 4, 5, 6, 7, 0, 1, 2, 3)));
#else
  return reverse_bits_lanes_portable(v);
#endif
}

#if defined(__AVX2__)
// Eight lanes, where the CPU has 256-bit integer vectors (two samplers' four dimensions at
// once: Sampler::get_2d_pairs_of_two). Without AVX2 the eight lanes would be two 128-bit
// halves, no cheaper than two four-lane draws, so the type exists only with it (which also
// keeps 32-byte vectors out of the argument ABI of builds without AVX: GCC's -Wpsabi).
using U32x8 = uint32_t __attribute__((vector_size(32)));
inline U32x8 reverse_bits_lanes(U32x8 v) {
#if defined(__GFNI__)
  const __m256i bytes_reversed =
      _mm256_gf2p8affine_epi64_epi8(__m256i(v), _mm256_set1_epi64x(0x8040201008040201LL), 0);
  // vpshufb shuffles within each 128-bit half, which holds whole 32-bit lanes.
  const __m256i reverse_each_lanes_bytes =
      _mm256_set_epi8(12, 13, 14, 15, 8, 9, 10, 11, 4, 5, 6, 7, 0, 1, 2, 3, 12, 13, 14, 15, 8, 9, 10, 11, 4, 5, 6, 7, 0, 1, 2, 3);
  return U32x8(_mm256_shuffle_epi8(bytes_reversed, reverse_each_lanes_bytes));
#else
  return reverse_bits_lanes_portable(v);
#endif
}
#endif

// Sobol dimension 1, bit-reversed: reverse(x(index)). Dimension 1 is linear over GF(2),
// x(index) = XOR of direction numbers v_k for the set bits k of index, with v_0 = 2^31 and
// v_k = v_{k-1} ^ (v_{k-1} >> 1); reversed, v_k is the polynomial (1 + z)^k (row k of
// Pascal's triangle mod 2), so reverse(x) is the index's polynomial with z replaced by 1 + z.
// That substitution factors into five steps, each of which folds every block of 2s bits
// onto the block below it: ten ALU operations, no table lookups on the sampler's path.
template <class U>
inline U sobol_dimension1_reversed(U index) {
  U v = index;
  v ^= (v & 0xaaaaaaaau) >> 1;
  v ^= (v & 0xccccccccu) >> 2;
  v ^= (v & 0xf0f0f0f0u) >> 4;
  v ^= (v & 0xff00ff00u) >> 8;
  v ^= (v & 0xffff0000u) >> 16;
  return v;
}

// sobol_dimension1_reversed(reverse_bits(w)) lane by lane, the y coordinate's input. By
// Lucas' theorem the map folds bit j onto bit i wherever j's bits include i's, so it is the
// Kronecker product of the same map on the 4 bytes and on the 8 bits of a byte. With GFNI the
// bits' part and the bit reversal within each byte are one affine transform (the product of
// their matrices); a byte shuffle reverses the bytes, and two folds are the bytes' part:
// eight operations where the five folds took fifteen (after the reversal, which the x
// coordinate needs anyway).
constexpr uint64_t gf2p8_sobol1_of_reversed_matrix() {
  // gf2p8affine's matrix: byte 7 - i of the qword is the row of output bit i, whose bit k
  // takes input bit k. Output bit i of the byte = XOR of the reversed byte's bits j with
  // j & i == i, reversed bit j being input bit 7 - j.
  uint64_t matrix = 0;
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < 8; ++j)
      if ((j & i) == i) matrix |= uint64_t(1) << (8 * (7 - i) + (7 - j));
  return matrix;
}
template <class U>
inline U fold_bytes(U v) {  // the bytes' part: byte j onto byte i where j includes i
  v ^= (v & 0xff00ff00u) >> 8;
  v ^= (v & 0xffff0000u) >> 16;
  return v;
}
inline U32x4 sobol_dimension1_of_reversed(U32x4 w) {
#if defined(__GFNI__) && defined(__SSSE3__)
  const __m128i bytes = _mm_gf2p8affine_epi64_epi8(__m128i(w), _mm_set1_epi64x(int64_t(gf2p8_sobol1_of_reversed_matrix())), 0);
  return fold_bytes(U32x4(_mm_shuffle_epi8(bytes, _mm_set_epi8(12, 13, 14, 15, 8, 9, 10, 11, 4, 5, 6, 7, 0, 1, 2, 3))));
#else
  return sobol_dimension1_reversed(reverse_bits_lanes(w));
#endif
}
#if defined(__AVX2__)
inline U32x8 sobol_dimension1_of_reversed(U32x8 w) {
#if defined(__GFNI__)
  const __m256i bytes =
      _mm256_gf2p8affine_epi64_epi8(__m256i(w), _mm256_set1_epi64x(int64_t(gf2p8_sobol1_of_reversed_matrix())), 0);
  const __m256i reverse_each_lanes_bytes =
      _mm256_set_epi8(12, 13, 14, 15, 8, 9, 10, 11, 4, 5, 6, 7, 0, 1, 2, 3, 12, 13, 14, 15, 8, 9, 10, 11, 4, 5, 6, 7, 0, 1, 2, 3);
  return fold_bytes(U32x8(_mm256_shuffle_epi8(bytes, reverse_each_lanes_bytes)));
#else
  return sobol_dimension1_reversed(reverse_bits_lanes(w));
#endif
}
#endif

// The hashed permutation inside nested_uniform_scramble, on a bit-reversed value; the
// multiplier is the seed's, (seed >> 16) | 1, which a caller may have computed once. Its
// first step depends on the value alone (scramble_premix): for the index shuffle, whose value
// is the sample's, a sampler computes it once for all its dimensions.
template <class U>
inline U scramble_premix(U v) {
  return v ^ (v * 0x3d20adeau);
}
template <class U>
inline U scramble_premixed(U premixed, U seed, U multiplier) {
  U v = premixed + seed;
  v *= multiplier;
  v ^= v * 0x05526c56u;
  v ^= v * 0x53a22864u;
  return v;
}
template <class U>
inline U scramble_reversed(U v, U seed, U multiplier) {
  return scramble_premixed(scramble_premix(v), seed, multiplier);
}
inline uint32_t seed_multiplier(uint32_t seed) { return (seed >> 16) | 1u; }
inline uint32_t scramble_reversed(uint32_t v, uint32_t seed) { return scramble_reversed(v, seed, seed_multiplier(seed)); }

// A pixel's dimension keys (DimensionKeys' seeds and multipliers), one dimension per lane.
template <class U>
struct KeyLanes {
  U shuffle_seed, shuffle_multiplier, x_seed, x_multiplier, y_seed, y_multiplier;
};
// Two sets of lanes joined into one (join: a __builtin_shufflevector of a's and b's lanes).
template <class Out, class In, class Join>
inline KeyLanes<Out> join_key_lanes(const KeyLanes<In>& a, const KeyLanes<In>& b, Join join) {
  return {join(a.shuffle_seed, b.shuffle_seed), join(a.shuffle_multiplier, b.shuffle_multiplier),
          join(a.x_seed, b.x_seed),             join(a.x_multiplier, b.x_multiplier),
          join(a.y_seed, b.y_seed),             join(a.y_multiplier, b.y_multiplier)};
}
// The scrambled pair's 32-bit fractions (Sampler::bits_with) lane by lane, from the sample
// index's premixed shuffle step (scramble_premix(reverse_bits(index))) and the lane's keys.
template <class U>
inline void scrambled_pair_lanes(U premixed_index, const KeyLanes<U>& k, U* x, U* y) {
  const U permuted = scramble_premixed(premixed_index, k.shuffle_seed, k.shuffle_multiplier);
  *x = reverse_bits_lanes(scramble_reversed(reverse_bits_lanes(permuted), k.x_seed, k.x_multiplier));  // reversed: the shuffled index
  *y = reverse_bits_lanes(scramble_reversed(sobol_dimension1_of_reversed(permuted), k.y_seed, k.y_multiplier));
}

}  // namespace sobol_detail

// What a dimension's scrambles of one pixel's sequence need, the same for all its samples:
// the dimension's hash and the three permutations' seeds with their odd multipliers
// (sobol_detail::scramble_reversed).
struct DimensionKeys {
  uint64_t key;
  uint32_t shuffle_seed, shuffle_multiplier;
  uint32_t x_seed, x_multiplier;
  uint32_t y_seed, y_multiplier;

  static DimensionKeys of(uint64_t pixel_key, uint32_t dimension) {
    const uint64_t key = hash_combine(pixel_key, dimension);
    const auto shuffle = uint32_t(key), x = uint32_t(key >> 32), y = uint32_t(mix_bits(key) >> 32);
    using sobol_detail::seed_multiplier;
    return {key, shuffle, seed_multiplier(shuffle), x, seed_multiplier(x), y, seed_multiplier(y)};
  }
};

// The dimension keys of one pixel's sequence, computed when first drawn and then shared by
// the pixel's samples: the renderer traces a pixel's samples of a pass one after another, and
// the hashes are a third of a draw's arithmetic. Stored by field (one array per key), so that
// the keys of consecutive dimensions load as vector lanes (Sampler::get_2d_pairs). Not
// thread-safe (one per tile renderer).
class PixelSequence {
 public:
  static constexpr uint32_t kCachedDimensions = 48;
  PixelSequence() = default;
  PixelSequence(uint64_t seed, uint64_t pixel_index) : m_pixel_key(pixel_key_of(seed, pixel_index)) {}
  static uint64_t pixel_key_of(uint64_t seed, uint64_t pixel_index) { return hash_combine(mix_bits(seed), pixel_index); }
  uint64_t pixel_key() const { return m_pixel_key; }
  // dimension < kCachedDimensions.
  DimensionKeys keys(uint32_t dimension) const {
    fill_to(dimension + 1);
    const uint32_t d = dimension;
    return {m_key[d], m_shuffle_seed[d], m_shuffle_multiplier[d], m_x_seed[d], m_x_multiplier[d], m_y_seed[d],
            m_y_multiplier[d]};
  }
  // The keys of dimensions first .. first + 3 (first + 4 <= kCachedDimensions), one lane each.
  using Lanes = sobol_detail::KeyLanes<sobol_detail::U32x4>;
  Lanes lanes(uint32_t first) const {
    fill_to(first + 4);
    auto load = [first](const uint32_t* field) {
      sobol_detail::U32x4 v;
      std::memcpy(&v, field + first, sizeof v);
      return v;
    };
    return {load(m_shuffle_seed), load(m_shuffle_multiplier), load(m_x_seed),
            load(m_x_multiplier), load(m_y_seed),             load(m_y_multiplier)};
  }
  uint64_t key(uint32_t dimension) const { return m_key[dimension]; }  // once lanes() or keys() filled it
#if defined(__AVX512DQ__) && defined(__AVX512VL__)
  // The hashes of dimensions first .. first + 3, one lane each, once lanes(first) filled them.
  uint64_t __attribute__((vector_size(32))) keys_from(uint32_t first) const {
    uint64_t __attribute__((vector_size(32))) v;
    std::memcpy(&v, m_key + first, sizeof v);
    return v;
  }
#endif

 private:
  void fill_to(uint32_t end) const {
    for (; m_filled < end; ++m_filled) {
      const DimensionKeys k = DimensionKeys::of(m_pixel_key, m_filled);
      m_key[m_filled] = k.key;
      m_shuffle_seed[m_filled] = k.shuffle_seed;
      m_shuffle_multiplier[m_filled] = k.shuffle_multiplier;
      m_x_seed[m_filled] = k.x_seed;
      m_x_multiplier[m_filled] = k.x_multiplier;
      m_y_seed[m_filled] = k.y_seed;
      m_y_multiplier[m_filled] = k.y_multiplier;
    }
  }

  uint64_t m_pixel_key = 0;
  mutable uint32_t m_filled = 0;
  mutable uint64_t m_key[kCachedDimensions];
  mutable uint32_t m_shuffle_seed[kCachedDimensions], m_shuffle_multiplier[kCachedDimensions];
  mutable uint32_t m_x_seed[kCachedDimensions], m_x_multiplier[kCachedDimensions];
  mutable uint32_t m_y_seed[kCachedDimensions], m_y_multiplier[kCachedDimensions];
};

// Owen-scrambled, shuffled Sobol points (Burley 2020, "Practical Hash-based Owen
// Scrambling"). Each call to get_2d() draws the next 2D dimension pair: for a fixed pixel
// and dimension the spp samples form a scrambled (0,2)-sequence, and dimension pairs are
// decorrelated by independent index shuffles. The draws are inline: a path vertex takes
// three or four of them, and the calls alone cost more than the arithmetic.
class Sampler {
 public:
  Sampler(uint64_t seed, uint64_t pixel_index, uint32_t sample_index)
      : m_pixel_key(PixelSequence::pixel_key_of(seed, pixel_index)),
        m_sample_index(sample_index),
        m_premixed_index(sobol_detail::scramble_premix(reverse_bits_u32(sample_index))) {}
  // The same values as Sampler(seed, pixel_index, sample_index) for the sequence's seed and
  // pixel, with the dimension keys from `sequence`, which must outlive the sampler.
  Sampler(const PixelSequence& sequence, uint32_t sample_index)
      : m_pixel_key(sequence.pixel_key()),
        m_sample_index(sample_index),
        m_premixed_index(sobol_detail::scramble_premix(reverse_bits_u32(sample_index))),
        m_sequence(&sequence) {}
  // The first coordinate of the next pair (the pair's dimension is used up), without the
  // second's arithmetic.
  float get_1d() {
    const DimensionKeys k = keys_at(m_dimension++);
    return bits_to_unit_float(first_coordinate_bits(shuffled_index(k), k));
  }
  // Floats keep the top 24 of the 32 scrambled bits (round down, so never 1).
  Vec2f get_2d() {
    const Bits b = next_bits();
    return {bits_to_unit_float(b.x), bits_to_unit_float(b.y)};
  }
  Vec2d get_2d_double() { return to_unit_doubles(next_bits()); }
  // The next N <= 4 pairs: the values of N calls of get_2d() (or get_2d_double()), computed
  // together, one dimension per vector lane (a path vertex draws three or four pairs, the
  // camera two; lane by lane the scalar arithmetic, so the same bits).
  template <size_t N>
  std::array<Vec2f, N> get_2d_pairs() {
    std::array<Vec2f, N> out;
    const LaneBits b = next_lane_bits<N>();
    if (!b.in_lanes) [[unlikely]] {
      get_2d_one_by_one(out.data(), N);
      return out;
    }
    using F32x4 = float __attribute__((vector_size(16)));
    using I32x4 = int32_t __attribute__((vector_size(16)));
    // bits_to_unit_float: the top 24 bits convert exactly (as signed, which they fit).
    const F32x4 x = __builtin_convertvector(I32x4(b.x >> 8), F32x4) * 0x1p-24f;
    const F32x4 y = __builtin_convertvector(I32x4(b.y >> 8), F32x4) * 0x1p-24f;
    // Interleaved into (x, y) pairs and stored whole (element by element, the caller's wider
    // loads of the array would wait for store forwarding to fail).
    const F32x4 pairs[2] = {__builtin_shufflevector(x, y, 0, 4, 1, 5), __builtin_shufflevector(x, y, 2, 6, 3, 7)};
    std::memcpy(out.data(), pairs, sizeof out);
    return out;
  }
  // The next N <= 4 pairs of two samplers at once: a.get_2d_pairs<N>() into (*out_a)[0 .. N - 1]
  // and b.get_2d_pairs<N>() into (*out_b)[0 .. N - 1], the same values. The pairs past N are
  // left with the values of the dimensions after them, which the samplers have not used (the
  // vector is stored whole: stored in parts, GCC goes through the stack). With AVX2 their eight dimensions run
  // in the lanes of one 256-bit vector (a's in lanes 0-3, b's in 4-7): the path loop draws
  // every live path's vertex dimensions, and this halves the vector arithmetic of the draws.
  template <size_t N>
  [[gnu::always_inline]] static void get_2d_pairs_of_two(Sampler& a, Sampler& b, std::array<Vec2f, 4>* out_a,
                                                         std::array<Vec2f, 4>* out_b) {
    static_assert(N >= 1 && N <= 4);
#if defined(__AVX2__)
    using namespace sobol_detail;
    if (!a.lanes_cached() || !b.lanes_cached()) [[unlikely]] {
      one_by_one_of_two<N>(a, b, out_a, out_b);
      return;
    }
    auto both = [](U32x4 low, U32x4 high) { return __builtin_shufflevector(low, high, 0, 1, 2, 3, 4, 5, 6, 7); };
    const PixelSequence::Lanes ka = a.m_sequence->lanes(a.m_dimension);
    // Two samples of one pixel at the same dimension (the renderer's chunks are pixel-major,
    // so most pairs of paths are) share the keys: one load each, broadcast to both halves.
    const bool shared_keys = a.m_sequence == b.m_sequence && a.m_dimension == b.m_dimension;
    const KeyLanes<U32x8> keys =
        shared_keys ? join_key_lanes<U32x8>(ka, ka, both) : join_key_lanes<U32x8>(ka, b.m_sequence->lanes(b.m_dimension), both);
    a.m_dimension += N;
    b.m_dimension += N;
    U32x8 x_bits, y_bits;
    scrambled_pair_lanes(both(U32x4{} + a.m_premixed_index, U32x4{} + b.m_premixed_index), keys, &x_bits, &y_bits);
    using F32x8 = float __attribute__((vector_size(32)));
    using I32x8 = int32_t __attribute__((vector_size(32)));
    // bits_to_unit_float, as get_2d_pairs.
    const F32x8 x = __builtin_convertvector(I32x8(x_bits >> 8), F32x8) * 0x1p-24f;
    const F32x8 y = __builtin_convertvector(I32x8(y_bits >> 8), F32x8) * 0x1p-24f;
    const F32x8 pairs_a = __builtin_shufflevector(x, y, 0, 8, 1, 9, 2, 10, 3, 11);
    const F32x8 pairs_b = __builtin_shufflevector(x, y, 4, 12, 5, 13, 6, 14, 7, 15);
    static_assert(sizeof *out_a == sizeof pairs_a);
    std::memcpy(static_cast<void*>(out_a->data()), &pairs_a, sizeof pairs_a);
    std::memcpy(static_cast<void*>(out_b->data()), &pairs_b, sizeof pairs_b);
#else
    one_by_one_of_two<N>(a, b, out_a, out_b);
#endif
  }
  template <size_t N>
  std::array<Vec2d, N> get_2d_double_pairs() {
    std::array<Vec2d, N> out;
    const uint32_t first = m_dimension;
    const LaneBits b = next_lane_bits<N>();
    if (!b.in_lanes) [[unlikely]] {
      for (size_t i = 0; i < N; ++i) out[i] = get_2d_double();
      return out;
    }
#if defined(__AVX512DQ__) && defined(__AVX512VL__)
    UnitDoubleLanes u;
    to_unit_double_lanes(b.x, b.y, m_sequence->keys_from(first) ^ uint64_t(m_sample_index), &u);
    for (size_t i = 0; i < N; ++i) out[i] = {u.x[i], u.y[i]};
#else
    for (size_t i = 0; i < N; ++i) out[i] = to_unit_doubles({b.x[i], b.y[i], m_sequence->key(first + uint32_t(i))});
#endif
    return out;
  }
  // Two samplers' next two pairs as doubles: a.get_2d_double_pairs<2>() into out_a[0 .. 1]
  // and b's into out_b[0 .. 1], the same values, together in four lanes (a camera sample
  // draws two pairs; a's dimensions in lanes 0-1, b's in 2-3).
  static void get_2d_double_pairs_of_two(Sampler& a, Sampler& b, Vec2d* out_a, Vec2d* out_b) {
#if defined(__AVX512DQ__) && defined(__AVX512VL__)
    using namespace sobol_detail;
    if (!a.lanes_cached() || !b.lanes_cached()) [[unlikely]] {
      std::copy_n(a.get_2d_double_pairs<2>().begin(), 2, out_a);
      std::copy_n(b.get_2d_double_pairs<2>().begin(), 2, out_b);
      return;
    }
    const uint32_t first_a = a.m_dimension, first_b = b.m_dimension;
    const PixelSequence::Lanes ka = a.m_sequence->lanes(first_a), kb = b.m_sequence->lanes(first_b);
    a.m_dimension += 2;
    b.m_dimension += 2;
    auto two_each = [](auto low, auto high) { return __builtin_shufflevector(low, high, 0, 1, 4, 5); };
    U32x4 x_bits, y_bits;
    scrambled_pair_lanes(two_each(U32x4{} + a.m_premixed_index, U32x4{} + b.m_premixed_index),
                         join_key_lanes<U32x4>(ka, kb, two_each), &x_bits, &y_bits);
    using U64x4 = uint64_t __attribute__((vector_size(32)));
    const U64x4 indices = two_each(U64x4{} + a.m_sample_index, U64x4{} + b.m_sample_index);
    UnitDoubleLanes u;
    to_unit_double_lanes(x_bits, y_bits, two_each(a.m_sequence->keys_from(first_a), b.m_sequence->keys_from(first_b)) ^ indices,
                         &u);
    out_a[0] = {u.x[0], u.y[0]};
    out_a[1] = {u.x[1], u.y[1]};
    out_b[0] = {u.x[2], u.y[2]};
    out_b[1] = {u.x[3], u.y[3]};
#else
    std::copy_n(a.get_2d_double_pairs<2>().begin(), 2, out_a);
    std::copy_n(b.get_2d_double_pairs<2>().begin(), 2, out_b);
#endif
  }
  // A pair from a reserved dimension, outside the sequence get_2d walks through, so that
  // drawing it (or not) leaves every other dimension unchanged. Stratified over the sample
  // indices like any other dimension.
  Vec2d get_2d_double_reserved(uint32_t dimension) const { return to_unit_doubles(bits_at(dimension)); }
  // Its first coordinate alone (the spectral camera's wavelength), for half the hashing.
  double get_1d_double_reserved(uint32_t dimension) const {
    const DimensionKeys k = DimensionKeys::of(m_pixel_key, dimension);
    return to_unit_double(first_coordinate_bits(shuffled_index(k), k), uint32_t(mix_bits(k.key ^ m_sample_index)));
  }
  // The spectral camera's wavelength (issue 9).
  static constexpr uint32_t kWavelengthDimension = 0x80000000u;

 private:
  template <size_t N>
  static void one_by_one_of_two(Sampler& a, Sampler& b, std::array<Vec2f, 4>* out_a, std::array<Vec2f, 4>* out_b) {
    const std::array<Vec2f, N> pairs_a = a.get_2d_pairs<N>(), pairs_b = b.get_2d_pairs<N>();
    std::copy_n(pairs_a.begin(), N, out_a->begin());
    std::copy_n(pairs_b.begin(), N, out_b->begin());
  }
  struct Bits {
    uint32_t x, y;  // the pair as 32-bit fractions
    uint64_t key;   // the dimension's hash
  };
  Bits next_bits() { return bits_at(m_dimension++); }
  // get_2d_pairs past the pixel's sequence: out of line, so that the lanes' path inlines.
  [[gnu::noinline]] void get_2d_one_by_one(Vec2f* out, size_t n) {
    for (size_t i = 0; i < n; ++i) out[i] = get_2d();
  }
  // The next N dimensions' Bits::x and Bits::y in lanes 0 .. N - 1, when their keys are in
  // the pixel's sequence (in_lanes; otherwise nothing is drawn and the caller draws one by one).
  struct LaneBits {
    sobol_detail::U32x4 x, y;
    bool in_lanes;
  };
  // Whether the next four dimensions' keys are in the pixel's sequence (PixelSequence::lanes).
  bool lanes_cached() const { return m_sequence && m_dimension + 4 <= PixelSequence::kCachedDimensions; }
  template <size_t N>
  LaneBits next_lane_bits() {
    static_assert(N >= 1 && N <= 4);
    using namespace sobol_detail;
    if (!lanes_cached()) return {U32x4{}, U32x4{}, false};
    const PixelSequence::Lanes k = m_sequence->lanes(m_dimension);
    m_dimension += N;
    LaneBits b{U32x4{}, U32x4{}, true};
    scrambled_pair_lanes(U32x4{} + m_premixed_index, k, &b.x, &b.y);
    return b;
  }

  // With S(v, k) = reverse(P_k(reverse(v))) the nested uniform scramble (P_k: the hashed
  // permutation) and the first Sobol dimension itself a bit reversal, the scrambled point
  //   shuffled = S(index, k_s),  x = S(sobol_0(shuffled), k_x),  y = S(sobol_1(shuffled), k_y)
  // simplifies to x = reverse(P_kx(shuffled)) and y = reverse(P_ky(reverse(sobol_1(shuffled)))),
  // with reverse(sobol_1) computed directly: three bit reversals per pair instead of eight.
  Bits bits_at(uint32_t dimension) const { return bits_with(keys_at(dimension)); }
  DimensionKeys keys_at(uint32_t dimension) const {
    if (m_sequence && dimension < PixelSequence::kCachedDimensions) return m_sequence->keys(dimension);
    return DimensionKeys::of(m_pixel_key, dimension);
  }
  Bits bits_with(const DimensionKeys& k) const {
    const uint32_t shuffled = shuffled_index(k);
    return {first_coordinate_bits(shuffled, k),
            reverse_bits_u32(sobol_detail::scramble_reversed(
                sobol_detail::sobol_dimension1_reversed(shuffled), k.y_seed, k.y_multiplier)),
            k.key};
  }
  // The sample index, shuffled per dimension.
  uint32_t shuffled_index(const DimensionKeys& k) const {
    return reverse_bits_u32(sobol_detail::scramble_premixed(m_premixed_index, k.shuffle_seed, k.shuffle_multiplier));
  }
  static uint32_t first_coordinate_bits(uint32_t shuffled, const DimensionKeys& k) {  // Bits::x
    return reverse_bits_u32(sobol_detail::scramble_reversed(shuffled, k.x_seed, k.x_multiplier));
  }
  // Scrambling randomises the digits below 2^-32; a hashed sub-ulp jitter (`low`) keeps the
  // doubles off a 2^-32 grid (matters for fine pupil tables).
  static double to_unit_double(uint32_t bits, uint32_t low) {
    constexpr double one_minus_epsilon = 0x1.fffffffffffffp-1;
    return std::min((double(bits) + double(low) * 0x1p-32) * 0x1p-32, one_minus_epsilon);
  }
#if defined(__AVX512DQ__) && defined(__AVX512VL__)
  // to_unit_doubles in four 64-bit lanes, from each lane's dimension hash ^ sample index:
  // the sub-ulp hash's multiplications and the conversions, lane by lane the scalar
  // arithmetic (every step exact but the one rounding of the sum, as there).
  struct UnitDoubleLanes {
    double __attribute__((vector_size(32))) x, y;
  };
  static void to_unit_double_lanes(sobol_detail::U32x4 x_bits, sobol_detail::U32x4 y_bits,
                                   uint64_t __attribute__((vector_size(32))) key_xor_index, UnitDoubleLanes* out) {
    using F64x4 = double __attribute__((vector_size(32)));
    const auto low = mix_bits_of(key_xor_index);
    auto unit = [](sobol_detail::U32x4 bits, decltype(low) low_word) {
      constexpr double one_minus_epsilon = 0x1.fffffffffffffp-1;
      const F64x4 v = (__builtin_convertvector(bits, F64x4) + __builtin_convertvector(low_word, F64x4) * 0x1p-32) * 0x1p-32;
      return v < one_minus_epsilon ? v : one_minus_epsilon;  // std::min(v, 1 - epsilon)
    };
    out->x = unit(x_bits, low & 0xffffffffu);
    out->y = unit(y_bits, low >> 32);
  }
#endif
  Vec2d to_unit_doubles(const Bits& b) const {
    const uint64_t low = mix_bits(b.key ^ m_sample_index);
    return {to_unit_double(b.x, uint32_t(low)), to_unit_double(b.y, uint32_t(low >> 32))};
  }

  uint64_t m_pixel_key;
  uint32_t m_sample_index;
  // The index shuffle's first step on reverse_bits_u32(m_sample_index), the same for every
  // dimension (sobol_detail::scramble_premix).
  uint32_t m_premixed_index;
  uint32_t m_dimension = 0;
  const PixelSequence* m_sequence = nullptr;  // the pixel's cached dimension keys, if any
};

// Hash-based nested uniform scramble: reverse, permute with a hash whose bits only depend
// on lower bits (Laine-Karras, constants by Vegdahl), reverse back.
uint32_t nested_uniform_scramble(uint32_t v, uint32_t seed);
// Sobol dimensions 0 and 1 (together a (0,2)-sequence in base 2), as 32-bit fractions.
uint32_t sobol_u32(uint32_t index, int dimension);

}  // namespace lr
