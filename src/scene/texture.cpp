#include "scene/texture.h"

#include <cmath>
#include <type_traits>
#include <vector>

#include "io/image_io.h"

namespace lr {
namespace {

// Texel index for an integer coordinate under a wrap mode. The lookups pass coordinates
// already reduced to about one period (reduce_to_period), so one conditional add or
// subtract wraps them: integer division, dozens of cycles, is left for anything else.
[[gnu::always_inline]] inline int wrap_index(int i, int n, WrapMode mode) {
  switch (mode) {
    case WrapMode::ClampToEdge:
      return i < 0 ? 0 : (i >= n ? n - 1 : i);
    case WrapMode::MirroredRepeat: {
      const int period = 2 * n;
      int k = i;
      if (k < 0) k += period;
      if (k >= period) k -= period;
      if (k < 0 || k >= period) {
        k = i % period;
        if (k < 0) k += period;
      }
      return k < n ? k : period - 1 - k;
    }
    case WrapMode::Repeat:
    default: {
      int k = i;
      if (k < 0) k += n;
      if (k >= n) k -= n;
      if (k < 0 || k >= n) {
        k = i % n;
        if (k < 0) k += n;
      }
      return k;
    }
  }
}

// floor(f) reduced by whole wrap periods (n texels, 2n mirrored) into [0, period], or clamped
// to [-1, n] at the edge, as a float: converting floor(f) to int directly is undefined once
// |uv| is large (a repeated texture with uv of 1e10). For |f| < 2^24 the reduction is exact,
// so wrap_index sees the same texel as it would for floor(f).
[[gnu::always_inline]] inline float reduce_to_period(float floor_f, int n, WrapMode mode) {
  const float nf = float(n);
  switch (mode) {
    case WrapMode::ClampToEdge: return std::fmin(std::fmax(floor_f, -1.0f), nf);
    case WrapMode::MirroredRepeat: return floor_f - 2.0f * nf * std::floor(floor_f / (2.0f * nf));
    case WrapMode::Repeat:
    default: return floor_f - nf * std::floor(floor_f / nf);
  }
}

// Integer texels decode through tables: the value OpenImageIO gives each level, then for
// colour channels of an sRGB texture the IEC 61966-2-1 curve, so a texel reads exactly as
// it would have from a float copy made at load time.
struct DecodeTable8 {
  float linear[256], srgb[256];
  DecodeTable8() {
    for (int i = 0; i < 256; ++i) {
      // OpenImageIO's uint8 -> float conversion (v * (1/255)); unorm8_value is the same, but
      // this table is built before OpenImageIO may be used.
      linear[i] = float(i) * (1.0f / 255.0f);
      srgb[i] = srgb_to_linear(linear[i]);
    }
  }
};
struct DecodeTable16 {
  std::vector<float> linear, srgb;
  DecodeTable16() : linear(65536), srgb(65536) {
    for (int i = 0; i < 65536; ++i) {
      linear[size_t(i)] = unorm16_value(uint16_t(i));
      srgb[size_t(i)] = srgb_to_linear(linear[size_t(i)]);
    }
  }
};
// Built at start-up (not on first use): a lookup then reads the table without a guard.
const DecodeTable8 g_decode_table8;
const DecodeTable8& decode_table8() { return g_decode_table8; }
const DecodeTable16& decode_table16() {
  static const DecodeTable16 table;
  return table;
}

// One texel as RGBA, expanded as glTF does, by its index y * width + x; the channel count
// is a template parameter so that the four fetches of a bilinear lookup do not each switch
// on it. C == 4 stands for four or more stored channels (the first four are used).
template <int C>
struct FloatFetch {
  const float* data;
  size_t stride;  // channels per stored texel
  std::array<float, 4> operator()(size_t i) const {
    const float* p = &data[i * (C == 4 ? stride : size_t(C))];
    if constexpr (C == 1) return {p[0], p[0], p[0], 1.0f};
    if constexpr (C == 2) return {p[0], p[0], p[0], p[1]};
    if constexpr (C == 3) return {p[0], p[1], p[2], 1.0f};
    return {p[0], p[1], p[2], p[3]};
  }
};

// Integer texels (T = uint8_t or uint16_t) through the colour table (sRGB or linear) and
// the linear one for alpha.
template <class T, int C>
struct IntegerFetch {
  const T* data;
  size_t stride;
  const float* colour;
  const float* alpha;
  std::array<float, 4> operator()(size_t i) const {
    const T* p = &data[i * (C == 4 ? stride : size_t(C))];
    if constexpr (C == 1) return {colour[p[0]], colour[p[0]], colour[p[0]], 1.0f};
    if constexpr (C == 2) return {colour[p[0]], colour[p[0]], colour[p[0]], alpha[p[1]]};
    if constexpr (C == 3) return {colour[p[0]], colour[p[1]], colour[p[2]], 1.0f};
    return {colour[p[0]], colour[p[1]], colour[p[2]], alpha[p[3]]};
  }
};

// The texels a lookup reads and their weights, whatever the storage: for a bilinear lookup
// the four around (fx, fy) with the weights of the +1 neighbours; for a nearest one, i00.
struct Footprint {
  size_t i00 = 0, i10 = 0, i01 = 0, i11 = 0;
  float ax = 0, ay = 0;
};

[[gnu::always_inline]] inline Footprint footprint(const Texture& t, float fx, float fy) {
  const size_t w = size_t(t.width);
  Footprint f;
  if (t.nearest) {
    const float xf = reduce_to_period(std::floor(fx + 0.5f), t.width, t.wrap_s);
    const float yf = reduce_to_period(std::floor(fy + 0.5f), t.height, t.wrap_t);
    f.i00 = size_t(wrap_index(int(yf), t.height, t.wrap_t)) * w + size_t(wrap_index(int(xf), t.width, t.wrap_s));
    return f;
  }
  const float x0f = std::floor(fx), y0f = std::floor(fy);
  f.ax = fx - x0f;
  f.ay = fy - y0f;
  const int xi = int(reduce_to_period(x0f, t.width, t.wrap_s)), yi = int(reduce_to_period(y0f, t.height, t.wrap_t));
  const size_t x0 = size_t(wrap_index(xi, t.width, t.wrap_s)), x1 = size_t(wrap_index(xi + 1, t.width, t.wrap_s));
  const size_t row0 = size_t(wrap_index(yi, t.height, t.wrap_t)) * w, row1 = size_t(wrap_index(yi + 1, t.height, t.wrap_t)) * w;
  f.i00 = row0 + x0;
  f.i10 = row0 + x1;
  f.i01 = row1 + x0;
  f.i11 = row1 + x1;
  return f;
}

// Bilinear (or nearest) blend of the footprint's texels, fetched by fetch(index).
template <class Fetch>
std::array<float, 4> filtered_lookup(const Fetch& fetch, const Footprint& f, bool nearest) {
  if (nearest) return fetch(f.i00);
  const auto a = fetch(f.i00), b = fetch(f.i10), c = fetch(f.i01), d = fetch(f.i11);
  const float ax = f.ax, ay = f.ay;
  std::array<float, 4> r;
  for (int i = 0; i < 4; ++i)
    r[i] = (1 - ay) * ((1 - ax) * a[i] + ax * b[i]) + ay * ((1 - ax) * c[i] + ax * d[i]);
  return r;
}

// Calls f with the fetch functor for the texture's storage and channel count.
template <class F>
[[gnu::always_inline]] inline auto with_fetch(const Texture& t, F&& f) {
  const size_t stride = size_t(t.channels);
  auto by_channels = [&](auto make) {
    switch (t.channels) {
      case 1: return f(make(std::integral_constant<int, 1>{}));
      case 2: return f(make(std::integral_constant<int, 2>{}));
      case 3: return f(make(std::integral_constant<int, 3>{}));
      default: return f(make(std::integral_constant<int, 4>{}));
    }
  };
  if (!t.texels8.empty()) [[likely]] {
    const DecodeTable8& d = decode_table8();
    const float* colour = t.srgb ? d.srgb : d.linear;
    return by_channels(
        [&](auto c) { return IntegerFetch<uint8_t, decltype(c)::value>{t.texels8.data(), stride, colour, d.linear}; });
  }
  if (!t.texels16.empty()) {
    const DecodeTable16& d = decode_table16();
    const float* colour = t.srgb ? d.srgb.data() : d.linear.data();
    return by_channels([&](auto c) {
      return IntegerFetch<uint16_t, decltype(c)::value>{t.texels16.data(), stride, colour, d.linear.data()};
    });
  }
  return by_channels([&](auto c) { return FloatFetch<decltype(c)::value>{t.texels.data(), stride}; });
}

bool has_texels(const Texture& t) {
  return t.width > 0 && t.height > 0 && t.channels > 0 &&
         (!t.texels.empty() || !t.texels8.empty() || !t.texels16.empty());
}

}  // namespace

std::array<float, 4> lookup_texture(const Texture& t, Vec2f uv) {
  if (!has_texels(t)) return {0.5f, 0.5f, 0.5f, 1.0f};
  // Texel centres sit at (i + 0.5) / n.
  const float fx = uv.x * float(t.width) - 0.5f;
  const float fy = uv.y * float(t.height) - 0.5f;
  if (!(std::isfinite(fx) && std::isfinite(fy))) [[unlikely]] return fetch_texel(t, 0, 0);
  const Footprint f = footprint(t, fx, fy);
  const bool nearest = t.nearest;
  return with_fetch(t, [&](const auto& fetch) { return filtered_lookup(fetch, f, nearest); });
}

std::array<float, 4> fetch_texel(const Texture& t, int x, int y) {
  if (!has_texels(t)) return {0.5f, 0.5f, 0.5f, 1.0f};
  const size_t i = size_t(y) * size_t(t.width) + size_t(x);
  return with_fetch(t, [&](const auto& fetch) { return fetch(i); });
}

Rgb mean_texel(const Texture& t) {
  if (!has_texels(t)) return {1, 1, 1};
  return with_fetch(t, [&](const auto& fetch) {
    double sum[3] = {0, 0, 0};
    for (size_t i = 0; i < t.texel_count(); ++i) {
      const auto v = fetch(i);
      for (int c = 0; c < 3; ++c) sum[c] += v[size_t(c)];
    }
    const double n = double(t.texel_count());
    return Rgb{float(sum[0] / n), float(sum[1] / n), float(sum[2] / n)};
  });
}

float lookup_base_alpha(const Scene& scene, const Material& m, const Vec2f uv_sets[2]) {
  float alpha = m.base_alpha;
  const TextureRef& ref = m.base_color_texture;
  if (ref.present()) {
    const Vec2f uv = transform_uv(ref, uv_sets[ref.texcoord == 1 ? 1 : 0]);
    alpha *= lookup_texture(scene.textures[size_t(ref.texture)], uv)[3];
  }
  if (const TextureRef& a = m.alpha_texture; a.present()) {
    const Texture& t = scene.textures[size_t(a.texture)];
    const auto v = lookup_texture(t, transform_uv(a, uv_sets[a.texcoord == 1 ? 1 : 0]));
    // An opacity map with an alpha channel (Blender's importer links the image's alpha);
    // a grey one by its value (3ds Max's mono channel output).
    alpha *= t.channels == 2 || t.channels == 4 ? v[3] : v[0];
  }
  return alpha;
}

}  // namespace lr
