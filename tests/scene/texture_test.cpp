// Texture lookups: the packed 8-bit layout gives exactly the floats of the plain one, and
// huge texture coordinates wrap without overflow.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "io/image_io.h"
#include "scene/load_scene.h"
#include "scene/texture.h"

namespace lr {
namespace {

// A w x h image of 8-bit levels (as read from a PNG: level / 255), pseudo-random content;
// with `grey`, R = G = B; with `opaque`, alpha 255.
LoadedImage eight_bit_image(int w, int h, int channels, uint32_t seed, bool grey = false, bool opaque = false) {
  LoadedImage img;
  img.width = w;
  img.height = h;
  img.channels = channels;
  img.is_8bit_or_16bit = true;
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> level(0, 255);
  img.pixels.resize(size_t(w) * size_t(h) * size_t(channels));
  for (float& v : img.pixels) v = float(level(rng)) / 255.0f;
  for (size_t i = 0; i < size_t(w) * size_t(h); ++i) {
    float* p = &img.pixels[i * size_t(channels)];
    if (grey && channels >= 3) p[1] = p[2] = p[0];
    if (opaque && (channels == 2 || channels == 4)) p[channels - 1] = 1.0f;
  }
  return img;
}

Texture without_packing(Texture t) {
  t.packed = {};
  return t;
}

TEST(Texture, PackedLookupsEqualPlainLookupsBitForBit) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> coord(-3.0f, 3.0f);
  // Packed layouts: grey (1 byte per texel), grey + alpha (2), RGB (3), RGBA (4).
  struct Case {
    int channels;
    bool grey, opaque;
    int bytes_per_texel;
  };
  for (const Case k : {Case{1, false, false, 1}, Case{2, false, true, 1}, Case{2, false, false, 2}, Case{3, true, false, 1},
                       Case{3, false, false, 3}, Case{4, true, false, 2}, Case{4, false, true, 3}, Case{4, false, false, 4}})
    for (bool srgb : {false, true})
      for (WrapMode wrap : {WrapMode::Repeat, WrapMode::ClampToEdge, WrapMode::MirroredRepeat})
        for (bool nearest : {false, true}) {
          SCOPED_TRACE(testing::Message() << k.channels << " channels, grey " << k.grey << ", opaque " << k.opaque
                                          << ", srgb " << srgb << ", wrap " << int(wrap) << ", nearest " << nearest);
          Texture packed =
              make_texture(eight_bit_image(13, 7, k.channels, uint32_t(k.channels), k.grey, k.opaque), "t", srgb);
          ASSERT_EQ(packed.packed.bytes_per_texel, k.bytes_per_texel);
          packed.wrap_s = wrap;
          packed.wrap_t = wrap == WrapMode::Repeat ? WrapMode::MirroredRepeat : WrapMode::Repeat;
          packed.nearest = nearest;
          const Texture plain = without_packing(packed);
          for (int i = 0; i < 500; ++i) {
            const Vec2f uv{coord(rng), coord(rng)};
            const auto a = lookup_texture(packed, uv), b = lookup_texture(plain, uv);
            for (int c = 0; c < 4; ++c) ASSERT_EQ(a[size_t(c)], b[size_t(c)]) << "uv " << uv.x << " " << uv.y;
          }
        }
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

TEST(Texture, ValuesOffTheEightBitLevelsAreNotPacked) {
  LoadedImage img = eight_bit_image(4, 4, 3, 1);
  img.pixels[5] = 1000.0f / 65535.0f;  // a 16-bit level
  EXPECT_TRUE(make_texture(img, "t", true).packed.empty());
  // One level that would have to decode to two different floats (texels edited after
  // loading) is refused too.
  Texture t = make_texture(eight_bit_image(4, 4, 1, 2), "t", false);
  EXPECT_FALSE(t.packed.empty());
  std::vector<float> file_values = t.texels;
  file_values[1] = file_values[0];
  t.texels[1] = t.texels[0] + 0.5f / 255.0f;
  EXPECT_FALSE(pack_texels(t, file_values));
  EXPECT_TRUE(t.packed.empty());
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
