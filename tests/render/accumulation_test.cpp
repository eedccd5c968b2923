// Exact accumulation (accumulator.h): fixed-point sums are independent of the order and
// grouping of samples, and a render split into sample ranges, or stopped and continued,
// gives the same bits as one render.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "core/error.h"
#include "core/rng.h"
#include "render/accumulator.h"
#include "render/renderer.h"
#include "scene/accel.h"
#include "test_scenes.h"

namespace lr {
namespace {

using test::add_material;
using test::add_quad;
using test::add_sphere;
using test::lambertian;
using test::make_pinhole;

// Values of every magnitude the renderer produces, both signs, all >= 2^-41 in magnitude
// (where the conversion is exact).
std::vector<float> mixed_values(size_t n, uint64_t seed) {
  Pcg32 rng(seed);
  std::vector<float> v(n);
  for (float& x : v) {
    const float magnitude = std::ldexp(1.0f + rng.next_float(), int(rng.next_u32() % 70) - 40);
    x = rng.next_u32() % 4 == 0 ? -magnitude : magnitude;
  }
  return v;
}

// The exact sum, independently: each value times 2^64 is an integer (long double holds
// the 24-bit significand exactly), summed in 128 bits.
__int128 exact_units(const std::vector<float>& values) {
  __int128 sum = 0;
  for (const float v : values) sum += __int128(std::ldexp((long double)v, 64));
  return sum;
}

__int128 units_of(const FixedSum& s) { return (__int128(s.high_word()) << 64) | __int128(s.low_word()); }

TEST(FixedSum, IsTheExactSumInAnyOrderAndGrouping) {
  std::vector<float> values = mixed_values(5000, 1);
  FixedSum forward;
  for (const float v : values) forward.add(v);
  EXPECT_TRUE(units_of(forward) == exact_units(values));

  std::mt19937 shuffle(2);
  for (int trial = 0; trial < 3; ++trial) {
    std::shuffle(values.begin(), values.end(), shuffle);
    // In three groups summed separately, then added.
    FixedSum parts[3];
    for (size_t i = 0; i < values.size(); ++i) parts[i % 3].add(values[i]);
    FixedSum total;
    total += parts[2];
    total += parts[0];
    total += parts[1];
    EXPECT_EQ(total, forward);
  }
  // Float addition in the same two orders differs: the reason for fixed point.
  float a = 0, b = 0;
  for (const float v : values) a += v;
  for (auto it = values.rbegin(); it != values.rend(); ++it) b += *it;
  EXPECT_NE(a, b);
}

TEST(FixedSum, ResolutionRangeAndRounding) {
  FixedSum s;
  s.add(0x1p-41f);  // the smallest power of two converted exactly: 2^23 units
  EXPECT_TRUE(units_of(s) == (__int128(1) << 23));
  FixedSum tiny;
  tiny.add(0x1p-70f);  // below 2^-64: rounded toward zero, both signs
  tiny.add(-0x1p-70f);
  tiny.add(-0x1.8p-64f);  // -1.5 units -> -1
  EXPECT_TRUE(units_of(tiny) == -1);

  // The largest accepted sample, as often as a pixel may receive one, stays in range and exact.
  const float largest = std::nextafter(FixedSum::kMaxSampleValue, 0.0f);
  FixedSum big, one_sample;
  one_sample.add(largest);
  for (int i = 0; i < 25; ++i) one_sample += one_sample;  // 2^25 = kMaxContributions copies
  static_assert(FixedSum::kMaxContributions == uint64_t(1) << 25);
  big.add(-largest);
  big += one_sample;
  EXPECT_EQ(big.to_double(), (0x1p25 - 1) * double(largest));
  EXPECT_GT(big.high_word(), 0);
}

TEST(FixedSum, WordsRoundTrip) {
  for (const float v : {0.0f, 1.0f, -1.0f, 0.3f, -0.3f, 1e10f, -1e-12f}) {
    FixedSum s;
    s.add(v);
    s.add(v);
    EXPECT_EQ(FixedSum::from_words(s.low_word(), s.high_word()), s) << v;
    EXPECT_EQ(s.to_double(), 2.0 * double(v)) << v;
  }
}

TEST(PixelSums, MeanIsTheWeightedMeanRoundedOnce) {
  PixelSums p;
  p.add({1.0f, 2.0f, 3.0f}, 0.25f);
  p.add({3.0f, 2.0f, 1.0f}, 0.75f);
  const Rgb m = p.mean();
  EXPECT_EQ(m.x, 2.5f);
  EXPECT_EQ(m.y, 2.0f);
  EXPECT_EQ(m.z, 1.5f);
  EXPECT_EQ(PixelSums{}.mean().x, 0.0f);  // no weight: black
}

// A glossy sphere on a floor under an area light and a sky: direct and indirect light, so
// every sample differs.
Scene lit_scene() {
  Scene s;
  s.environment.constant = {0.15f, 0.2f, 0.3f};
  const int floor = add_material(s, lambertian({0.7f, 0.7f, 0.7f}));
  Material glossy;
  glossy.base_color = {0.8f, 0.3f, 0.2f};
  glossy.roughness = 0.35f;
  const int ball = add_material(s, glossy);
  Material light;
  light.base_color = {0, 0, 0};
  light.emissive = {6, 6, 5};
  const int lamp = add_material(s, light);
  add_quad(s, {-2, 0, 2}, {4, 0, 0}, {0, 0, -4}, floor);
  add_sphere(s, {0, 0.5f, 0}, 0.5f, ball, 12, 24);
  add_quad(s, {-0.5f, 2, -0.5f}, {1, 0, 0}, {0, 0, 1}, lamp);
  return s;
}

RenderSettings settings_for(PixelFilter filter) {
  RenderSettings rs;
  rs.width = 40;  // partial tiles at the right and bottom
  rs.height = 21;
  rs.spp = 21;
  rs.max_depth = 4;
  rs.seed = 5;
  rs.quiet = true;
  rs.threads = 2;
  rs.filter = filter;
  return rs;
}

bool same_bits(const ImageRgb& a, const ImageRgb& b) {
  return a.width == b.width && a.height == b.height &&
         std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(Rgb)) == 0;
}

TEST(Accumulation, RangesRenderedSeparatelyAndAddedEqualOneRender) {
  const Scene scene = lit_scene();
  const Accel accel(scene);
  const Camera camera = make_pinhole({0, 1.2, 3.5}, {0, 0.4, 0}, 0.55, 40, 21);
  for (PixelFilter filter : {PixelFilter::Box, PixelFilter::Gaussian}) {
    const RenderSettings rs = settings_for(filter);
    const RenderResult whole = render_image(accel, camera, rs);
    for (const uint32_t n : {1u, 2u, 3u, 7u}) {
      RenderState total = make_render_state(rs, {0, 21});
      for (uint32_t k = 0; k < n; ++k) {
        // Uneven ranges: k * 21 / n.
        RenderState part = make_render_state(rs, {k * 21 / n, (k + 1) * 21 / n});
        render_passes(accel, camera, rs, part);
        total.film.sums().add(part.film.sums());
        total.stats += part.stats;
      }
      EXPECT_TRUE(same_bits(total.film.develop(), whole.image)) << "filter " << int(filter) << ", " << n << " ranges";
      EXPECT_EQ(total.stats.scene_rays, whole.stats.scene_rays);
      EXPECT_EQ(total.stats.camera_samples, whole.stats.camera_samples);
    }
  }
}

TEST(Accumulation, StoppedAndContinuedEqualsUninterrupted) {
  const Scene scene = lit_scene();
  const Accel accel(scene);
  const Camera camera = make_pinhole({0, 1.2, 3.5}, {0, 0.4, 0}, 0.55, 20, 10);
  for (PixelFilter filter : {PixelFilter::Box, PixelFilter::Gaussian}) {
    RenderSettings rs = settings_for(filter);
    rs.width = 20;
    rs.height = 10;
    rs.spp = 2 * int(kPassSamples) + 3;  // three passes
    const RenderResult whole = render_image(accel, camera, rs);
    // Stop at the first checkpoint (after one pass) ...
    std::atomic<bool> stop{false};
    RenderControl control;
    control.stop = &stop;
    control.checkpoint = [&](const RenderState&) { stop = true; };
    RenderState state = make_render_state(rs, {0, uint32_t(rs.spp)});
    render_passes(accel, camera, rs, state, control);
    EXPECT_FALSE(state.complete());
    EXPECT_EQ(state.min_tile_samples(), kPassSamples);
    // ... and continue to the end.
    render_passes(accel, camera, rs, state);
    EXPECT_TRUE(state.complete());
    EXPECT_TRUE(same_bits(state.film.develop(), whole.image)) << "filter " << int(filter);
    EXPECT_EQ(state.stats.scene_rays, whole.stats.scene_rays);
  }
}

TEST(Accumulation, SamplesBeyondTheFixedPointRangeAreDroppedAndCounted) {
  Scene scene;
  scene.environment.constant = {0.5f, 0.5f, 0.5f};
  Material hot;
  hot.emissive = {1e12f, 1, 1};  // above kMaxSampleValue = 2^38
  const int m = add_material(scene, hot);
  add_quad(scene, {-10, -10, -1}, {10, 0, 0}, {0, 20, 0}, m);  // the left half of the view
  const Accel accel(scene);
  const Camera camera = make_pinhole({0, 0, 0}, {0, 0, -1}, 0.5, 32, 32);
  RenderSettings rs = settings_for(PixelFilter::Box);
  rs.width = rs.height = 32;
  rs.spp = 4;
  rs.max_depth = 1;
  const RenderResult r = render_image(accel, camera, rs);
  EXPECT_GE(r.stats.out_of_range_samples, 15u * 32u * 4u);
  EXPECT_LE(r.stats.out_of_range_samples, 17u * 32u * 4u);
  EXPECT_EQ(r.stats.nonfinite_samples, 0u);
  EXPECT_EQ(r.image.at(2, 5).x, 0.0f);
  EXPECT_FLOAT_EQ(r.image.at(30, 5).x, 0.5f);
}

TEST(Accumulation, TooManySamplesForTheRangeIsAnInputError) {
  RenderSettings rs = settings_for(PixelFilter::Gaussian);
  rs.spp = int(FixedSum::kMaxContributions);  // times a 5x5 footprint
  EXPECT_THROW(make_render_state(rs, {0, 1}), InputError);
  rs.filter = PixelFilter::Box;
  EXPECT_NO_THROW(make_render_state(rs, {0, 1}));
  EXPECT_THROW(make_render_state(rs, {3, 3}), InputError);  // empty range
}

}  // namespace
}  // namespace lr
