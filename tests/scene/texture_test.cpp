// Texture lookups: 8- and 16-bit texels stay as stored and decode to exactly the floats a
// load-time decoding gives; bilinear filtering; huge texture coordinates wrap without
// overflow.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "io/image_io.h"
#include "scene/load_scene.h"
#include "scene/texture.h"

namespace lr {
namespace {

// A w x h image of 8-bit codes, pseudo-random content; with `grey`, R = G = B; with
// `opaque`, alpha 255.
LoadedImage eight_bit_image(int w, int h, int channels, uint32_t seed, bool grey = false, bool opaque = false) {
  LoadedImage img;
  img.width = w;
  img.height = h;
  img.channels = channels;
  img.is_8bit_or_16bit = true;
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> level(0, 255);
  img.pixels8.resize(size_t(w) * size_t(h) * size_t(channels));
  for (uint8_t& v : img.pixels8) v = uint8_t(level(rng));
  for (size_t i = 0; i < size_t(w) * size_t(h); ++i) {
    uint8_t* p = &img.pixels8[i * size_t(channels)];
    if (grey && channels >= 3) p[1] = p[2] = p[0];
    if (opaque && (channels == 2 || channels == 4)) p[channels - 1] = 255;
  }
  return img;
}

// The float texture the same file gives when read as float and decoded once at load time
// (what textures were before): OpenImageIO's code / 255, and the sRGB curve on colour
// channels (RGB, or the grey of 1 and 2 channels).
Texture float_copy(const LoadedImage& img, bool srgb) {
  Texture t;
  t.width = img.width;
  t.height = img.height;
  t.channels = img.channels;
  const int colour = img.channels >= 3 ? 3 : 1;
  for (size_t i = 0; i < img.pixels8.size(); ++i) {
    const float v = unorm8_value(img.pixels8[i]);
    t.texels.push_back(srgb && int(i % size_t(img.channels)) < colour ? srgb_to_linear(v) : v);
  }
  return t;
}

// 8-bit textures stay 8-bit in memory (w h channels bytes, fewer channels when grey or
// opaque) and every lookup gives exactly the floats of the texture decoded at load time.
TEST(Texture, EightBitTexelsStayEightBitAndLookUpLikeTheDecodedFloats) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> coord(-3.0f, 3.0f);
  struct Case {
    int channels;
    bool grey, opaque;
    int stored_channels;
  };
  for (const Case k : {Case{1, false, false, 1}, Case{2, false, true, 1}, Case{2, false, false, 2}, Case{3, true, false, 1},
                       Case{3, false, false, 3}, Case{4, true, false, 2}, Case{4, false, true, 3}, Case{4, false, false, 4}})
    for (bool srgb : {false, true})
      for (WrapMode wrap : {WrapMode::Repeat, WrapMode::ClampToEdge, WrapMode::MirroredRepeat})
        for (bool nearest : {false, true}) {
          SCOPED_TRACE(testing::Message() << k.channels << " channels, grey " << k.grey << ", opaque " << k.opaque
                                          << ", srgb " << srgb << ", wrap " << int(wrap) << ", nearest " << nearest);
          const LoadedImage img = eight_bit_image(13, 7, k.channels, uint32_t(k.channels), k.grey, k.opaque);
          Texture t = make_texture(img, "t", srgb);
          ASSERT_EQ(t.channels, k.stored_channels);
          ASSERT_EQ(t.memory_bytes(), size_t(13 * 7 * k.stored_channels));
          Texture plain = float_copy(img, srgb);
          for (Texture* x : {&t, &plain}) {
            x->wrap_s = wrap;
            x->wrap_t = wrap == WrapMode::Repeat ? WrapMode::MirroredRepeat : WrapMode::Repeat;
            x->nearest = nearest;
          }
          for (int i = 0; i < 500; ++i) {
            const Vec2f uv{coord(rng), coord(rng)};
            const auto a = lookup_texture(t, uv), b = lookup_texture(plain, uv);
            for (int c = 0; c < 4; ++c) ASSERT_EQ(a[size_t(c)], b[size_t(c)]) << "uv " << uv.x << " " << uv.y;
          }
        }
}

// 16-bit texels stay 16-bit and decode by code / 65535 (and the sRGB curve for colour).
TEST(Texture, SixteenBitTexelsStaySixteenBit) {
  LoadedImage img;
  img.width = 2;
  img.height = 1;
  img.channels = 2;
  img.is_8bit_or_16bit = true;
  img.pixels16 = {0, 65535, 32768, 1000};
  const Texture t = make_texture(img, "t", true);
  EXPECT_EQ(t.memory_bytes(), 8u);
  EXPECT_EQ(fetch_texel(t, 0, 0)[0], 0.0f);
  EXPECT_EQ(fetch_texel(t, 0, 0)[3], 1.0f);
  EXPECT_NEAR(fetch_texel(t, 1, 0)[1], srgb_to_linear(32768.0f / 65535), 1e-6);
  EXPECT_NEAR(fetch_texel(t, 1, 0)[3], 1000.0 / 65535, 1e-7);  // alpha stays linear
}

TEST(Texture, PlainLookupFollowsBilinearInterpolation) {
  // 2x1 RGB texture, clamped: the midpoint between the texel centres is their mean, and
  // grey and grey+alpha expand as glTF says.
  Texture t;
  t.width = 2;
  t.height = 1;
  t.channels = 3;
  t.texels = {0.0f, 0.2f, 1.0f, 1.0f, 0.6f, 0.0f};
  t.wrap_s = t.wrap_t = WrapMode::ClampToEdge;
  const auto mid = lookup_texture(t, {0.5f, 0.5f});
  EXPECT_NEAR(mid[0], 0.5f, 1e-6);
  EXPECT_NEAR(mid[1], 0.4f, 1e-6);
  EXPECT_NEAR(mid[2], 0.5f, 1e-6);
  EXPECT_EQ(mid[3], 1.0f);
  const auto quarter = lookup_texture(t, {0.25f, 0.5f});  // centre of texel 0
  EXPECT_NEAR(quarter[1], 0.2f, 1e-6);
  t.channels = 2;
  t.texels = {0.3f, 0.5f, 0.7f, 1.0f};
  const auto ga = lookup_texture(t, {0.5f, 0.5f});
  EXPECT_NEAR(ga[0], 0.5f, 1e-6);
  EXPECT_NEAR(ga[2], 0.5f, 1e-6);
  EXPECT_NEAR(ga[3], 0.75f, 1e-6);
}

TEST(Texture, HugeCoordinatesWrapWithoutOverflow) {
  // 4x2 grey texture with distinct texels; u = 2^30 puts the lookup at x = 2^32 exactly (a
  // texel boundary in float), far beyond int: Repeat and MirroredRepeat land on texel 0
  // (2^32 is a multiple of both periods), ClampToEdge on the last texel; -2^30 on the first.
  Texture t;
  t.width = 4;
  t.height = 2;
  t.channels = 1;
  t.texels = {0.1f, 0.2f, 0.3f, 0.4f, 0.5f, 0.6f, 0.7f, 0.8f};
  const float huge = 1073741824.0f;  // 2^30
  const float v = 0.25f;             // centre of row 0
  for (bool nearest : {false, true}) {
    t.nearest = nearest;
    t.wrap_t = WrapMode::ClampToEdge;
    for (WrapMode wrap : {WrapMode::Repeat, WrapMode::MirroredRepeat}) {
      t.wrap_s = wrap;
      EXPECT_FLOAT_EQ(lookup_texture(t, {huge, v})[0], 0.1f);
      EXPECT_FLOAT_EQ(lookup_texture(t, {-huge, v})[0], 0.1f);
    }
    t.wrap_s = WrapMode::ClampToEdge;
    EXPECT_FLOAT_EQ(lookup_texture(t, {huge, v})[0], 0.4f);
    EXPECT_FLOAT_EQ(lookup_texture(t, {-huge, v})[0], 0.1f);
    EXPECT_FLOAT_EQ(lookup_texture(t, {0.375f, 1e30f})[0], 0.6f);  // texel 1 of the last row (clamped)
  }
}

}  // namespace
}  // namespace lr
