// Core math and sampling: warps against their analytic definitions, chi-square tests of
// uniformity, low-discrepancy properties of the Sampler, distributions, transforms.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <numbers>
#include <set>
#include <vector>

#include "core/denormals.h"
#include "core/error.h"
#include "core/rng.h"
#include "core/sampling.h"
#include "core/transform.h"

namespace lr {
namespace {

// Upper critical value of chi-square with k degrees of freedom at significance alpha,
// Wilson-Hilferty approximation (accurate to <1% for k >= 10).
double chi_square_critical(int k, double z_alpha) {
  const double a = 2.0 / (9.0 * k);
  const double c = 1.0 - a + z_alpha * std::sqrt(a);
  return k * c * c * c;
}
constexpr double kZ0001 = 3.0902;  // one-sided normal quantile for alpha = 0.001

TEST(ConcentricDisk, MapsSquareCornersAndCentreAsDefined) {
  EXPECT_DOUBLE_EQ(concentric_sample_disk({0.5, 0.5}).x, 0.0);
  const Vec2d right = concentric_sample_disk({1.0, 0.5});
  EXPECT_NEAR(right.x, 1.0, 1e-15);
  EXPECT_NEAR(right.y, 0.0, 1e-15);
  const Vec2d top = concentric_sample_disk({0.5, 1.0});
  EXPECT_NEAR(top.x, 0.0, 1e-15);
  EXPECT_NEAR(top.y, 1.0, 1e-15);
  // A square corner lands on the circle at 45 degrees.
  const Vec2d corner = concentric_sample_disk({1.0, 1.0});
  EXPECT_NEAR(corner.x, std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(corner.y, std::sqrt(0.5), 1e-15);
}

TEST(ConcentricDisk, InverseRoundTripsEverywhere) {
  Pcg32 rng(7);
  for (int i = 0; i < 100000; ++i) {
    const Vec2d u{rng.next_double(), rng.next_double()};
    const Vec2d p = concentric_sample_disk(u);
    ASSERT_LE(p.x * p.x + p.y * p.y, 1.0 + 1e-12);
    const Vec2d back = inverse_concentric_sample_disk(p);
    ASSERT_NEAR(back.x, u.x, 1e-9) << u.x << "," << u.y;
    ASSERT_NEAR(back.y, u.y, 1e-9) << u.x << "," << u.y;
  }
}

// Points in equal-area cells of the disk: rings at radius sqrt(i / rings), equal sectors.
double disk_chi_square(const std::vector<Vec2d>& points, int rings, int sectors) {
  std::vector<int> counts(size_t(rings * sectors), 0);
  for (const Vec2d& p : points) {
    const double r2 = p.x * p.x + p.y * p.y;
    const int ring = std::min(int(r2 * rings), rings - 1);
    double phi = std::atan2(p.y, p.x);
    if (phi < 0) phi += 2 * std::numbers::pi;
    const int sector = std::min(int(phi / (2 * std::numbers::pi) * sectors), sectors - 1);
    ++counts[size_t(ring * sectors + sector)];
  }
  const double expected = double(points.size()) / double(counts.size());
  double chi2 = 0;
  for (int c : counts) chi2 += (c - expected) * (c - expected) / expected;
  return chi2;
}

TEST(ConcentricDisk, RandomPointsAreUniformByChiSquare) {
  Pcg32 rng(12345);
  std::vector<Vec2d> points;
  for (int i = 0; i < 200000; ++i) points.push_back(concentric_sample_disk({rng.next_double(), rng.next_double()}));
  const int rings = 10, sectors = 16;
  EXPECT_LT(disk_chi_square(points, rings, sectors), chi_square_critical(rings * sectors - 1, kZ0001));
}

TEST(ConcentricDisk, ChiSquareDetectsANonUniformWarp) {
  // The naive polar map (r = u) crowds the centre: the same test must reject it.
  Pcg32 rng(12345);
  std::vector<Vec2d> points;
  for (int i = 0; i < 200000; ++i) {
    const double r = rng.next_double(), phi = 2 * std::numbers::pi * rng.next_double();
    points.push_back({r * std::cos(phi), r * std::sin(phi)});
  }
  EXPECT_GT(disk_chi_square(points, 10, 16), chi_square_critical(159, kZ0001));
}

TEST(Sampler, SamePixelAndIndexGiveTheSameValues) {
  Sampler a(42, 1234, 7), b(42, 1234, 7), c(42, 1235, 7);
  const Vec2f a0 = a.get_2d(), b0 = b.get_2d(), c0 = c.get_2d();
  EXPECT_EQ(a0.x, b0.x);
  EXPECT_EQ(a0.y, b0.y);
  EXPECT_NE(a0.x, c0.x);
}

// A (0,2)-sequence in base 2: the first 2^m points put exactly one point in each elementary
// interval of area 2^-m, for every shape 2^-a x 2^-(m-a). Owen scrambling and index
// shuffling preserve this. `draw(sampler)` returns one dimension pair's point.
template <typename Draw>
void expect_elementary_intervals_stratified(int m, int dim_pairs, uint64_t seed, uint64_t pixel, Draw draw) {
  const int n = 1 << m;
  for (int dim_pair = 0; dim_pair < dim_pairs; ++dim_pair) {
    std::vector<Vec2d> pts;
    for (int i = 0; i < n; ++i) {
      Sampler s(seed, pixel, uint32_t(i));
      for (int d = 0; d < dim_pair; ++d) s.get_2d();
      pts.push_back(draw(s));
    }
    for (int a = 0; a <= m; ++a) {
      const int nx = 1 << a, ny = 1 << (m - a);
      std::set<int> cells;
      for (const Vec2d& p : pts) cells.insert(int(p.y * ny) * nx + int(p.x * nx));
      EXPECT_EQ(int(cells.size()), n) << "dimension pair " << dim_pair << ", intervals " << nx << "x" << ny;
    }
  }
}

TEST(Sampler, FirstPowerOfTwoSamplesAreStratifiedInEveryElementaryInterval) {
  expect_elementary_intervals_stratified(8, 3, 99, 555, [](Sampler& s) { return s.get_2d_double(); });
}

TEST(Sampler, FloatSamplesAreStratifiedLikeDoubles) {
  // get_2d() keeps the top 24 bits of the same scrambled pair: the same elementary intervals.
  expect_elementary_intervals_stratified(10, 4, 7, 31337, [](Sampler& s) {
    const Vec2f u = s.get_2d();
    return Vec2d{double(u.x), double(u.y)};
  });
}

TEST(Sampler, DoubleAndFloatDrawTheSamePoint) {
  for (uint32_t i = 0; i < 1000; ++i) {
    Sampler a(5, 77, i), b(5, 77, i);
    for (int d = 0; d < 6; ++d) {
      const Vec2d u = a.get_2d_double();
      const Vec2f f = b.get_2d();
      ASSERT_NEAR(u.x, double(f.x), 0x1p-24);
      ASSERT_NEAR(u.y, double(f.y), 0x1p-24);
    }
  }
}

TEST(Sampler, NestedUniformScrambleIsAPermutationThatKeepsPrefixes) {
  // Owen scrambling maps each dyadic interval [k 2^-j, (k+1) 2^-j) onto another one: values
  // sharing their top j bits keep sharing them, and 2^16 distinct inputs stay distinct.
  std::set<uint32_t> images;
  for (uint32_t v = 0; v < 65536; ++v) images.insert(nested_uniform_scramble(v << 16, 0x1234567u));
  EXPECT_EQ(images.size(), 65536u);
  Pcg32 rng(11);
  for (int trial = 0; trial < 10000; ++trial) {
    const uint32_t a = rng.next_u32(), seed = rng.next_u32();
    const int j = int(rng.next_u32() % 32);
    const uint32_t mask = j == 0 ? 0u : ~0u << (32 - j);
    const uint32_t b = (a & mask) | (rng.next_u32() & ~mask);
    ASSERT_EQ(nested_uniform_scramble(a, seed) & mask, nested_uniform_scramble(b, seed) & mask);
  }
}

TEST(Sampler, BitReversalReversesEveryBit) {
  // Against the definition, bit by bit: bit j of v becomes bit 31 - j (whichever instruction
  // set reverse_bits_u32 uses on this build).
  auto by_definition = [](uint32_t v) {
    uint32_t r = 0;
    for (int j = 0; j < 32; ++j)
      if (v & (1u << j)) r |= 1u << (31 - j);
    return r;
  };
  for (int j = 0; j < 32; ++j) ASSERT_EQ(reverse_bits_u32(1u << j), 1u << (31 - j)) << j;
  Pcg32 rng(23);
  for (int trial = 0; trial < 100000; ++trial) {
    const uint32_t v = rng.next_u32();
    ASSERT_EQ(reverse_bits_u32(v), by_definition(v)) << v;
    ASSERT_EQ(reverse_bits_u32_portable(v), by_definition(v)) << v;
  }
}

TEST(Sampler, SobolDimensionOneOfAReversedValueInLanesIsTheFoldOfItsReversal) {
  // sobol_detail::sobol_dimension1_of_reversed (with GFNI a byte-matrix product, a byte
  // shuffle and two folds) against its definition, sobol_dimension1_reversed(reverse(w)),
  // lane by lane, on single bits and random values.
  using namespace sobol_detail;
  Pcg32 rng(41);
  for (int trial = 0; trial < 20000; ++trial) {
    U32x4 w;
    for (int k = 0; k < 4; ++k) w[k] = trial < 8 ? (1u << (4 * (trial % 8) + k)) : rng.next_u32();
    const U32x4 got = sobol_dimension1_of_reversed(w);
    for (int k = 0; k < 4; ++k)
      ASSERT_EQ(got[k], sobol_dimension1_reversed(reverse_bits_u32(w[k]))) << std::hex << w[k];
  }
}

TEST(Sampler, PixelSequenceKeysGiveTheSameValues) {
  // A sampler drawing its dimension keys from a pixel's shared table (filled lazily by
  // whichever of the pixel's samplers gets there first) against one hashing them itself,
  // past the table's end too, floats and doubles, and the reserved dimensions.
  const PixelSequence sequence(77, 4321);
  for (uint32_t i = 0; i < 64; ++i) {
    Sampler shared(sequence, i), own(77, 4321, i);
    const uint32_t draws = PixelSequence::kCachedDimensions - 5 + 7 * (i % 3);  // 43, 50, 57
    for (uint32_t d = 0; d < draws; ++d) {
      if (d % 2) {
        const Vec2f a = shared.get_2d(), b = own.get_2d();
        ASSERT_EQ(a.x, b.x);
        ASSERT_EQ(a.y, b.y);
      } else {
        const Vec2d a = shared.get_2d_double(), b = own.get_2d_double();
        ASSERT_EQ(a.x, b.x);
        ASSERT_EQ(a.y, b.y);
      }
    }
    ASSERT_EQ(shared.get_1d_double_reserved(Sampler::kWavelengthDimension),
              own.get_1d_double_reserved(Sampler::kWavelengthDimension));
  }
}

TEST(Sampler, PairsInLanesAreTheOneByOneDraws) {
  // get_2d_pairs / get_2d_double_pairs (four dimensions in vector lanes) against get_2d /
  // get_2d_double on a sampler hashing its own keys, bit for bit, in blocks of 1 to 4 that
  // walk through the pixel's sequence and past its end (the one-by-one fallback).
  const PixelSequence sequence(19, 8765);
  for (uint32_t i = 0; i < 256; ++i) {
    Sampler lanes(sequence, i), own(19, 8765, i);
    for (uint32_t block = 0, d = 0; d < PixelSequence::kCachedDimensions + 12; ++block) {
      auto expect_same = [&](const auto& pairs, bool doubles) {
        for (const auto& a : pairs) {
          Vec2d b;
          if (doubles) {
            b = own.get_2d_double();
          } else {
            const Vec2f f = own.get_2d();
            b = {double(f.x), double(f.y)};
          }
          ASSERT_EQ(double(a.x), b.x) << "sample " << i << ", dimension " << d;
          ASSERT_EQ(double(a.y), b.y) << "sample " << i << ", dimension " << d;
          ++d;
        }
      };
      switch (block % 5) {
        case 0: expect_same(lanes.get_2d_pairs<1>(), false); break;
        case 1: expect_same(lanes.get_2d_pairs<3>(), false); break;
        case 2: expect_same(lanes.get_2d_pairs<4>(), false); break;
        case 3: expect_same(lanes.get_2d_double_pairs<2>(), true); break;
        default: expect_same(lanes.get_2d_double_pairs<4>(), true); break;
      }
    }
  }
}

TEST(Sampler, TwoSamplersDrawnTogetherAreEachOnesOwnDraws) {
  // get_2d_pairs_of_two and get_2d_double_pairs_of_two (two samplers' dimensions in one
  // vector where the CPU has the lanes) against each sampler's one-by-one get_2d and
  // get_2d_double on a copy hashing its own keys, bit for bit: samplers of two pixels and of one pixel, at different dimensions, blocks of 1 to 4,
  // into the sequence's end and past it (the fallback).
  const PixelSequence first(3, 1001), second(3, 2002);
  for (uint32_t i = 0; i < 128; ++i) {
    Sampler a(first, i), b(i % 2 ? second : first, 255 - i);
    Sampler own_a(3, 1001, i), own_b(3, i % 2 ? 2002 : 1001, 255 - i);
    for (uint32_t skip = 0; skip < i % 3; ++skip) {  // b a dimension or two ahead of a
      b.get_2d();
      own_b.get_2d();
    }
    for (uint32_t block = 0; block < 20; ++block) {
      if (block % 5 == 4) {  // the camera's doubles, two pairs each
        std::array<Vec2d, 2> doubles_a{}, doubles_b{};
        Sampler::get_2d_double_pairs_of_two(a, b, doubles_a.data(), doubles_b.data());
        for (uint32_t k = 0; k < 2; ++k) {
          const Vec2d expect_a = own_a.get_2d_double(), expect_b = own_b.get_2d_double();
          ASSERT_EQ(doubles_a[k].x, expect_a.x) << "sample " << i << ", block " << block;
          ASSERT_EQ(doubles_a[k].y, expect_a.y) << "sample " << i << ", block " << block;
          ASSERT_EQ(doubles_b[k].x, expect_b.x) << "sample " << i << ", block " << block;
          ASSERT_EQ(doubles_b[k].y, expect_b.y) << "sample " << i << ", block " << block;
        }
      }
      std::array<Vec2f, 4> pairs_a{}, pairs_b{};
      const uint32_t n = 1 + (block + i) % 4;
      switch (n) {
        case 1: Sampler::get_2d_pairs_of_two<1>(a, b, &pairs_a, &pairs_b); break;
        case 2: Sampler::get_2d_pairs_of_two<2>(a, b, &pairs_a, &pairs_b); break;
        case 3: Sampler::get_2d_pairs_of_two<3>(a, b, &pairs_a, &pairs_b); break;
        default: Sampler::get_2d_pairs_of_two<4>(a, b, &pairs_a, &pairs_b); break;
      }
      for (uint32_t k = 0; k < n; ++k) {
        const Vec2f expect_a = own_a.get_2d(), expect_b = own_b.get_2d();
        ASSERT_EQ(pairs_a[k].x, expect_a.x) << "sample " << i << ", block " << block;
        ASSERT_EQ(pairs_a[k].y, expect_a.y) << "sample " << i << ", block " << block;
        ASSERT_EQ(pairs_b[k].x, expect_b.x) << "sample " << i << ", block " << block;
        ASSERT_EQ(pairs_b[k].y, expect_b.y) << "sample " << i << ", block " << block;
      }
    }
  }
}

TEST(Sampler, DrawsAreBurleysScrambledSobolPointsByDefinition) {
  // Against Burley 2020's construction written out here on its own, with the hashed
  // permutation in its original form (Laine-Karras, Vegdahl's constants; no step shared
  // between dimensions): shuffled = S(index, k_s), x = S(sobol_0(shuffled), k_x),
  // y = S(sobol_1(shuffled), k_y), S(v, k) = reverse(P_k(reverse(v))). Scalar draws, lanes,
  // and the doubles' top 32 bits.
  auto reverse = [](uint32_t v) {
    uint32_t r = 0;
    for (int j = 0; j < 32; ++j)
      if (v & (1u << j)) r |= 1u << (31 - j);
    return r;
  };
  auto scramble = [&](uint32_t v, uint32_t seed) {
    v = reverse(v);
    v ^= v * 0x3d20adeau;
    v += seed;
    v *= (seed >> 16) | 1u;
    v ^= v * 0x05526c56u;
    v ^= v * 0x53a22864u;
    return reverse(v);
  };
  auto sobol_1 = [](uint32_t index) {  // direction numbers v_0 = 2^31, v_k = v_{k-1} ^ (v_{k-1} >> 1)
    uint32_t x = 0, v = 0x80000000u;
    for (int k = 0; k < 32; ++k, v ^= v >> 1)
      if (index & (1u << k)) x ^= v;
    return x;
  };
  const PixelSequence sequence(5, 31337);
  for (uint32_t i = 0; i < 300; ++i) {
    Sampler scalar(5, 31337, i), lanes(sequence, i);
    for (uint32_t d = 0; d < 12; d += 4) {
      const std::array<Vec2f, 4> pairs = lanes.get_2d_pairs<4>();
      for (uint32_t k = 0; k < 4; ++k) {
        const DimensionKeys keys = DimensionKeys::of(PixelSequence::pixel_key_of(5, 31337), d + k);
        const uint32_t shuffled = scramble(i, keys.shuffle_seed);
        const float x = bits_to_unit_float(scramble(reverse(shuffled), keys.x_seed));
        const float y = bits_to_unit_float(scramble(sobol_1(shuffled), keys.y_seed));
        const Vec2f a = scalar.get_2d();
        ASSERT_EQ(a.x, x) << "sample " << i << ", dimension " << d + k;
        ASSERT_EQ(a.y, y) << "sample " << i << ", dimension " << d + k;
        ASSERT_EQ(pairs[k].x, x);
        ASSERT_EQ(pairs[k].y, y);
      }
    }
  }
}

TEST(Sampler, ValuesStayInsideTheUnitSquare) {
  for (uint32_t i = 0; i < 4096; ++i) {
    Sampler s(1, 2, i);
    for (int d = 0; d < 4; ++d) {
      const Vec2f u = s.get_2d();
      ASSERT_GE(u.x, 0.0f);
      ASSERT_LT(u.x, 1.0f);
      ASSERT_GE(u.y, 0.0f);
      ASSERT_LT(u.y, 1.0f);
    }
  }
}

TEST(Sampling, CosineHemisphereIsTheConcentricDiskLifted) {
  // The float map (polynomial cos/sin) against the double concentric map: same point to
  // float precision, everywhere on a fine grid including the wedge boundaries.
  for (int i = 0; i <= 400; ++i)
    for (int j = 0; j <= 400; ++j) {
      const Vec2f u{std::min(i / 400.0f, 0x1.fffffep-1f), std::min(j / 400.0f, 0x1.fffffep-1f)};
      const Vec2d d = concentric_sample_disk({double(u.x), double(u.y)});
      const Vec3f w = cosine_sample_hemisphere(u);
      ASSERT_NEAR(w.x, d.x, 2e-6) << u.x << " " << u.y;
      ASSERT_NEAR(w.y, d.y, 2e-6) << u.x << " " << u.y;
      ASSERT_NEAR(w.z, std::sqrt(std::max(0.0, 1.0 - d.x * d.x - d.y * d.y)), 2e-3) << u.x << " " << u.y;
      ASSERT_NEAR(length(w), 1.0f, 1e-5f);
    }
}

TEST(Sampling, CosineHemisphereFollowsCosineLawByChiSquare) {
  // Bin cos(theta)^2, which is uniform on [0,1) for a cosine-weighted hemisphere.
  Pcg32 rng(3);
  const int bins = 50, n = 100000;
  std::vector<int> counts(bins, 0);
  for (int i = 0; i < n; ++i) {
    const Vec3f w = cosine_sample_hemisphere({rng.next_float(), rng.next_float()});
    ASSERT_NEAR(length(w), 1.0f, 1e-5f);
    ++counts[std::min(int(w.z * w.z * bins), bins - 1)];
  }
  double chi2 = 0;
  for (int c : counts) chi2 += (c - n / double(bins)) * (c - n / double(bins)) / (n / double(bins));
  EXPECT_LT(chi2, chi_square_critical(bins - 1, kZ0001));
}

TEST(Sampling, CosineHemispheresInLanesAreTheOneByOneMaps) {
  // cosine_sample_hemispheres (eight points per vector) against cosine_sample_hemisphere,
  // bit for bit: a grid with the wedge boundaries and the centre (0.5, 0.5), random points,
  // and every count from 1 to 20 (partly filled vectors).
  std::vector<Vec2f> u;
  for (int i = 0; i <= 64; ++i)
    for (int j = 0; j <= 64; ++j) u.push_back({std::min(i / 64.0f, 0x1.fffffep-1f), std::min(j / 64.0f, 0x1.fffffep-1f)});
  Pcg32 rng(41);
  for (int i = 0; i < 20000; ++i) u.push_back({rng.next_float(), rng.next_float()});
  auto expect_same = [](std::span<const Vec2f> points) {
    std::vector<Vec3f> lanes(points.size());
    cosine_sample_hemispheres(points, lanes);
    for (size_t i = 0; i < points.size(); ++i) {
      const Vec3f w = cosine_sample_hemisphere(points[i]);
      ASSERT_EQ(lanes[i].x, w.x) << points[i].x << " " << points[i].y;
      ASSERT_EQ(lanes[i].y, w.y) << points[i].x << " " << points[i].y;
      ASSERT_EQ(lanes[i].z, w.z) << points[i].x << " " << points[i].y;
    }
  };
  expect_same(u);
  for (size_t n = 1; n <= 20; ++n) expect_same(std::span(u).subspan(4000, n));
}

TEST(Distribution1D, SamplesFollowWeightsAndPdfIntegratesToOne) {
  const std::vector<double> w{1, 0, 3, 6};
  Distribution1D d(w);
  EXPECT_DOUBLE_EQ(d.total(), 10.0);
  EXPECT_DOUBLE_EQ(d.pmf(2), 0.3);
  Pcg32 rng(5);
  std::vector<int> counts(4, 0);
  const int n = 100000;
  for (int i = 0; i < n; ++i) {
    double pdf = 0;
    const double x = d.sample_continuous(rng.next_double(), &pdf);
    ASSERT_GT(pdf, 0.0);
    ASSERT_DOUBLE_EQ(pdf, d.pdf(x));
    ++counts[size_t(x * 4)];
  }
  EXPECT_EQ(counts[1], 0);
  double chi2 = 0;
  for (int i : {0, 2, 3}) chi2 += std::pow(counts[size_t(i)] - n * w[size_t(i)] / 10, 2) / (n * w[size_t(i)] / 10);
  EXPECT_LT(chi2, 13.8);  // chi-square, 2 dof, alpha = 0.001
}

// The guide table only changes where the search starts: for every u the guided
// distribution draws the cell the bisection draws, with the same pmf and remapped u. Weight
// sets with zero cells (leading, trailing, in runs), one dominant cell and 10,000 uneven
// ones; u at every CDF edge, just below and above it, at the guide's j / n points and
// random, plus 0, the largest double below 1 and values outside [0, 1).
TEST(Distribution1D, GuidedDrawsTheSameCellsAsBisection) {
  Pcg32 rng(17);
  std::vector<std::vector<double>> sets{{1}, {0, 0, 2, 0}, {5, 0, 0, 0, 0, 1e-9, 0}, {1, 1, 1, 1, 1, 1, 1, 1}};
  std::vector<double> uneven(10000), dominant(300, 1e-6);
  for (double& w : uneven) w = rng.next_double() < 0.2 ? 0.0 : std::pow(rng.next_double(), 6.0);
  dominant[123] = 1e6;
  sets.push_back(uneven);
  sets.push_back(dominant);
  for (const std::vector<double>& w : sets) {
    const Distribution1D plain(w), guided(w, true);
    std::vector<double> us{0.0, 0x1.fffffffffffffp-1, -0.25, 1.0, 1.5};
    double edge = 0;
    for (double x : w) {
      edge += x / plain.total();
      us.insert(us.end(), {edge, std::nextafter(edge, 0.0), std::nextafter(edge, 1.0)});
    }
    for (size_t j = 0; j < w.size(); ++j) {
      const double u = double(j) / double(w.size());
      us.insert(us.end(), {u, std::nextafter(u, 0.0), std::nextafter(u, 1.0)});
    }
    for (int i = 0; i < 20000; ++i) us.push_back(rng.next_double());
    for (double u : us) {
      double pmf_a = -1, pmf_b = -1, rest_a = -1, rest_b = -1;
      const size_t a = plain.sample_discrete(u, &pmf_a, &rest_a), b = guided.sample_discrete(u, &pmf_b, &rest_b);
      ASSERT_EQ(a, b) << "u = " << u << ", " << w.size() << " cells";
      ASSERT_EQ(pmf_a, pmf_b);
      ASSERT_EQ(rest_a, rest_b);
    }
  }
}

// A few cells (at most 8) are found by counting the CDF edges at or below u. The same weights
// with nine zero cells appended have the same CDF over the first cells and are searched by
// the guide table and by bisection: every u in [0, 1) at the edges, beside them and random
// must draw the same cell, pmf and remapped u.
TEST(Distribution1D, FewCellsDrawTheSameCellsAsTheSearches) {
  Pcg32 rng(29);
  std::vector<std::vector<double>> sets{{1}, {2, 2}, {0, 0, 2, 0}, {5, 0, 0, 0, 0, 1e-9, 0}, {1, 1, 1, 1, 1, 1, 1, 1}};
  for (int k = 0; k < 20; ++k) {
    std::vector<double> w(1 + rng.next_u32() % 8);
    for (double& x : w) x = rng.next_double() < 0.3 ? 0.0 : rng.next_double();
    w[rng.next_u32() % w.size()] += 0.5;
    sets.push_back(w);
  }
  for (const std::vector<double>& w : sets) {
    std::vector<double> padded = w;
    padded.resize(w.size() + 9, 0.0);
    const Distribution1D few(w, true), searched(padded), guided(padded, true);
    std::vector<double> us{0.0, 0x1.fffffffffffffp-1};
    double edge = 0;
    for (double x : w) {
      edge += x / few.total();
      if (edge < 1) us.insert(us.end(), {edge, std::nextafter(edge, 0.0), std::nextafter(edge, 1.0)});
    }
    for (int i = 0; i < 5000; ++i) us.push_back(rng.next_double());
    for (double u : us) {
      if (!(u < 1)) continue;  // (an edge's neighbour)
      double pmf[3], rest[3];
      const size_t a = few.sample_discrete(u, &pmf[0], &rest[0]);
      const size_t b = searched.sample_discrete(u, &pmf[1], &rest[1]);
      const size_t c = guided.sample_discrete(u, &pmf[2], &rest[2]);
      ASSERT_EQ(a, b) << "u = " << u << ", " << w.size() << " cells";
      ASSERT_EQ(a, c) << "u = " << u << ", " << w.size() << " cells";
      ASSERT_EQ(pmf[0], pmf[1]);
      ASSERT_EQ(pmf[0], pmf[2]);
      ASSERT_EQ(rest[0], rest[1]);
      ASSERT_EQ(rest[0], rest[2]);
    }
  }
}

// sample_discrete_float (float edges and a table for at most 8 cells) against
// sample_discrete(double(u)): the same cell and float(pmf) for floats at every CDF edge, one
// float either side of it and random, for few cells (zero-width ones among them) and many
// (the fallback).
TEST(Distribution1D, FloatDrawsAreTheDoubleDraws) {
  Pcg32 rng(31);
  std::vector<std::vector<double>> sets{{1}, {2, 2}, {0, 0, 2, 0}, {5, 0, 0, 0, 0, 1e-9, 0}, {1, 1, 1, 1, 1, 1, 1, 1},
                                        {1, 3, 0, 2, 1, 1, 1, 1, 4}};
  for (int k = 0; k < 40; ++k) {
    std::vector<double> w(1 + rng.next_u32() % 12);
    for (double& x : w) x = rng.next_double() < 0.3 ? 0.0 : rng.next_double();
    w[rng.next_u32() % w.size()] += 0.5;
    sets.push_back(w);
  }
  for (const std::vector<double>& w : sets) {
    const Distribution1D d(w, true);
    std::vector<float> us{0.0f, 0x1.fffffep-1f, 1.0f, -0.0f};
    double edge = 0;
    for (double x : w) {
      edge += x / d.total();
      const float f = float(edge);
      us.insert(us.end(), {f, std::nextafter(f, 0.0f), std::nextafter(f, 2.0f)});
    }
    for (int i = 0; i < 5000; ++i) us.push_back(rng.next_float());
    for (float u : us) {
      float pmf = -1;
      double pmf_d = -1;
      const size_t a = d.sample_discrete_float(u, &pmf);
      const size_t b = d.sample_discrete(double(u), &pmf_d);
      ASSERT_EQ(a, b) << "u = " << u << ", " << w.size() << " cells";
      ASSERT_EQ(pmf, float(pmf_d)) << "u = " << u << ", " << w.size() << " cells";
    }
  }
}

TEST(Distribution2D, PdfMatchesSampleDensityAndIntegratesToOne) {
  const size_t nx = 4, ny = 3;
  std::vector<double> w(nx * ny);
  for (size_t i = 0; i < w.size(); ++i) w[i] = double((i * 7) % 5);
  Distribution2D d(w, nx, ny);
  double integral = 0;
  for (size_t y = 0; y < ny; ++y)
    for (size_t x = 0; x < nx; ++x) integral += d.pdf({(x + 0.5) / nx, (y + 0.5) / ny}) / double(nx * ny);
  EXPECT_NEAR(integral, 1.0, 1e-12);
  Pcg32 rng(11);
  for (int i = 0; i < 10000; ++i) {
    double pdf = 0;
    const Vec2d p = d.sample({rng.next_double(), rng.next_double()}, &pdf);
    ASSERT_NEAR(pdf, d.pdf(p), 1e-9);
    ASSERT_GT(w[size_t(p.y * ny) * nx + size_t(p.x * nx)], 0.0);
  }
}

TEST(Transform, QuaternionRotatesXIntoYAboutZ) {
  const double s = std::sqrt(0.5);
  const Mat4 r = Mat4::rotate_quaternion(0, 0, s, s);  // 90 degrees about +z
  const Vec3d p = r.apply_point({1, 0, 0});
  EXPECT_NEAR(p.x, 0, 1e-12);
  EXPECT_NEAR(p.y, 1, 1e-12);
}

TEST(Transform, InverseAffineUndoesTheTransform) {
  const Mat4 m = Mat4::translate({1, 2, 3}) * Mat4::rotate_quaternion(0.1, 0.2, 0.3, 0.9) * Mat4::scale({2, 3, 4});
  const Mat4 inv = inverse_affine(m);
  const Vec3d p{0.3, -1.7, 2.2};
  const Vec3d q = inv.apply_point(m.apply_point(p));
  EXPECT_NEAR(q.x, p.x, 1e-12);
  EXPECT_NEAR(q.y, p.y, 1e-12);
  EXPECT_NEAR(q.z, p.z, 1e-12);
}

TEST(Transform, LookAtPointsMinusZAtTheTarget) {
  const Mat4 m = Mat4::look_at({1, 2, 3}, {1, 2, -7}, {0, 1, 0});
  const Vec3d forward = m.apply_vector({0, 0, -1});
  EXPECT_NEAR(forward.z, -1, 1e-12);
  const Vec3d up = m.apply_vector({0, 1, 0});
  EXPECT_NEAR(up.y, 1, 1e-12);
  const Vec3d right = m.apply_vector({1, 0, 0});
  EXPECT_NEAR(right.x, 1, 1e-12);
}

TEST(Frame, IsOrthonormalForAnyNormal) {
  Pcg32 rng(9);
  for (int i = 0; i < 1000; ++i) {
    const Vec3f n = uniform_sample_sphere({rng.next_float(), rng.next_float()});
    const Framef f = Framef::from_normal(n);
    ASSERT_NEAR(dot(f.s, f.t), 0, 1e-5);
    ASSERT_NEAR(dot(f.s, f.n), 0, 1e-5);
    ASSERT_NEAR(length(f.s), 1, 1e-5);
    ASSERT_NEAR(length(f.t), 1, 1e-5);
  }
}

TEST(FlushDenormalsScope, FlushesInsideAndRestoresIeeeAfter) {
  volatile float denormal = 1e-39f;  // below FLT_MIN = 1.18e-38
  volatile float one = 1.0f;
  ASSERT_GT(denormal * one, 0.0f);
  {
    const FlushDenormalsScope scope;
#if defined(__SSE__) || defined(_M_X64)
    EXPECT_EQ(denormal * one, 0.0f);  // DAZ: the denormal input reads as zero
#endif
  }
  EXPECT_GT(denormal * one, 0.0f);
}

TEST(InputError, FormatsPathLineColumn) {
  const InputError e(FileLoc{"lens.dat", 3, 7}, "non-numeric value 'abc'");
  EXPECT_STREQ(e.what(), "lens.dat:3:7: non-numeric value 'abc'");
  EXPECT_STREQ(InputError::for_option("--spp", "must be positive").what(), "--spp: must be positive");
}

}  // namespace
}  // namespace lr

namespace lr {
namespace {

// Sobol dimension 1 from its definition: the generator matrix columns v_k = v_{k-1} ^ (v_{k-1} >> 1).
uint32_t sobol_dimension1_by_definition(uint32_t index) {
  uint32_t x = 0, v = 0x80000000u;
  for (int k = 0; k < 32; ++k, v ^= v >> 1)
    if (index & (1u << k)) x ^= v;
  return x;
}

TEST(Sobol, TabulatedDimensionOneMatchesTheDefinition) {
  Pcg32 rng(77);
  for (uint32_t i = 0; i < 4096; ++i) ASSERT_EQ(sobol_u32(i, 1), sobol_dimension1_by_definition(i)) << i;
  for (int i = 0; i < 100000; ++i) {
    const uint32_t index = rng.next_u32();
    ASSERT_EQ(sobol_u32(index, 1), sobol_dimension1_by_definition(index)) << index;
  }
  // The first points of dimension 1 are 0, 1/2, 3/4, 1/4 (as 32-bit fractions).
  EXPECT_EQ(sobol_u32(1, 1), 0x80000000u);
  EXPECT_EQ(sobol_u32(2, 1), 0xc0000000u);
  EXPECT_EQ(sobol_u32(3, 1), 0x40000000u);
}

}  // namespace
}  // namespace lr
