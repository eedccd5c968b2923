#include "scene/texture.h"

#include <cmath>

namespace lr {
namespace {

// Texel index for an integer coordinate under a wrap mode.
int wrap_index(int i, int n, WrapMode mode) {
  switch (mode) {
    case WrapMode::ClampToEdge:
      return i < 0 ? 0 : (i >= n ? n - 1 : i);
    case WrapMode::MirroredRepeat: {
      const int period = 2 * n;
      int k = i % period;
      if (k < 0) k += period;
      return k < n ? k : period - 1 - k;
    }
    case WrapMode::Repeat:
    default: {
      int k = i % n;
      return k < 0 ? k + n : k;
    }
  }
}

// floor(f) reduced by whole wrap periods (n texels, 2n mirrored) into [0, period], or clamped
// to [-1, n] at the edge, as a float: converting floor(f) to int directly is undefined once
// |uv| is large (a repeated texture with uv of 1e10). For |f| < 2^24 the reduction is exact,
// so wrap_index sees the same texel as it would for floor(f).
float reduce_to_period(float floor_f, int n, WrapMode mode) {
  const float nf = float(n);
  switch (mode) {
    case WrapMode::ClampToEdge: return std::fmin(std::fmax(floor_f, -1.0f), nf);
    case WrapMode::MirroredRepeat: return floor_f - 2.0f * nf * std::floor(floor_f / (2.0f * nf));
    case WrapMode::Repeat:
    default: return floor_f - nf * std::floor(floor_f / nf);
  }
}

// One texel as RGBA, expanded as glTF does; the channel count is a template parameter so
// that the four fetches of a bilinear lookup do not each switch on it.
template <int C>
std::array<float, 4> fetch(const Texture& t, int x, int y) {
  // C == 4 stands for four or more stored channels (the first four are used).
  const size_t stride = C == 4 ? size_t(t.channels) : size_t(C);
  const float* p = &t.texels[(size_t(y) * size_t(t.width) + size_t(x)) * stride];
  if constexpr (C == 1) return {p[0], p[0], p[0], 1.0f};
  if constexpr (C == 2) return {p[0], p[0], p[0], p[1]};
  if constexpr (C == 3) return {p[0], p[1], p[2], 1.0f};
  return {p[0], p[1], p[2], p[3]};
}

std::array<float, 4> fetch_packed(const Texture& t, int x, int y) {
  const uint32_t v = t.packed.rgba[size_t(y) * size_t(t.width) + size_t(x)];
  const auto& l = t.packed.levels;
  return {l[0][v & 0xffu], l[1][(v >> 8) & 0xffu], l[2][(v >> 16) & 0xffu], l[3][v >> 24]};
}

// Bilinear (or nearest) lookup with texel fetches by Fetch(t, x, y).
template <std::array<float, 4> (*Fetch)(const Texture&, int, int)>
std::array<float, 4> filtered_lookup(const Texture& t, float fx, float fy) {
  if (t.nearest) {
    const float xf = reduce_to_period(std::floor(fx + 0.5f), t.width, t.wrap_s);
    const float yf = reduce_to_period(std::floor(fy + 0.5f), t.height, t.wrap_t);
    return Fetch(t, wrap_index(int(xf), t.width, t.wrap_s), wrap_index(int(yf), t.height, t.wrap_t));
  }
  const float x0f = std::floor(fx), y0f = std::floor(fy);
  const float ax = fx - x0f, ay = fy - y0f;
  const int xi = int(reduce_to_period(x0f, t.width, t.wrap_s)), yi = int(reduce_to_period(y0f, t.height, t.wrap_t));
  const int x0 = wrap_index(xi, t.width, t.wrap_s), x1 = wrap_index(xi + 1, t.width, t.wrap_s);
  const int y0 = wrap_index(yi, t.height, t.wrap_t), y1 = wrap_index(yi + 1, t.height, t.wrap_t);
  const auto a = Fetch(t, x0, y0), b = Fetch(t, x1, y0), c = Fetch(t, x0, y1), d = Fetch(t, x1, y1);
  std::array<float, 4> r;
  for (int i = 0; i < 4; ++i)
    r[i] = (1 - ay) * ((1 - ax) * a[i] + ax * b[i]) + ay * ((1 - ax) * c[i] + ax * d[i]);
  return r;
}

}  // namespace

std::array<float, 4> lookup_texture(const Texture& t, Vec2f uv) {
  if (t.width <= 0 || t.height <= 0 || t.texels.empty()) return {0.5f, 0.5f, 0.5f, 1.0f};
  // Texel centres sit at (i + 0.5) / n.
  const float fx = uv.x * float(t.width) - 0.5f;
  const float fy = uv.y * float(t.height) - 0.5f;
  const bool finite = std::isfinite(fx) && std::isfinite(fy);
  if (!t.packed.empty()) return finite ? filtered_lookup<fetch_packed>(t, fx, fy) : fetch_packed(t, 0, 0);
  if (!finite) {
    switch (t.channels) {
      case 1: return fetch<1>(t, 0, 0);
      case 2: return fetch<2>(t, 0, 0);
      case 3: return fetch<3>(t, 0, 0);
      default: return fetch<4>(t, 0, 0);
    }
  }
  switch (t.channels) {
    case 1: return filtered_lookup<fetch<1>>(t, fx, fy);
    case 2: return filtered_lookup<fetch<2>>(t, fx, fy);
    case 3: return filtered_lookup<fetch<3>>(t, fx, fy);
    default: return filtered_lookup<fetch<4>>(t, fx, fy);
  }
}

bool pack_texels(Texture& t, std::span<const float> file_values) {
  t.packed = {};
  const int ch = t.channels;
  const size_t n = size_t(t.width) * size_t(t.height);
  if (ch < 1 || ch > 4 || n == 0 || t.texels.size() != n * size_t(ch) || file_values.size() != t.texels.size())
    return false;
  // Stored channel s feeds RGBA channel c: grey feeds R, G and B; alpha is channel 3.
  auto source_of = [ch](int c) { return ch <= 2 ? (c < 3 ? 0 : (ch == 2 ? 1 : -1)) : (c < ch ? c : -1); };
  PackedTexels p;
  std::array<std::array<bool, 256>, 4> seen{};
  p.rgba.resize(n);
  for (int c = 0; c < 4; ++c)
    if (source_of(c) < 0) p.levels[size_t(c)][0] = 1.0f;  // a missing alpha reads 1 (level 0)
  for (size_t i = 0; i < n; ++i) {
    uint32_t word = 0;
    for (int c = 0; c < 4; ++c) {
      const int s = source_of(c);
      if (s < 0) continue;
      const size_t k = i * size_t(ch) + size_t(s);
      const float level_f = file_values[k] * 255.0f;
      const long level = std::lround(level_f);
      // Not an 8-bit level (a 16-bit file): packing would lose precision.
      if (!(level >= 0 && level <= 255 && std::fabs(level_f - float(level)) < 1e-3f)) return false;
      float& decoded = p.levels[size_t(c)][size_t(level)];
      bool& known = seen[size_t(c)][size_t(level)];
      if (!known) {
        decoded = t.texels[k];
        known = true;
      } else if (decoded != t.texels[k]) {
        return false;  // the level does not decode to one value
      }
      word |= uint32_t(level) << (8 * c);
    }
    p.rgba[i] = word;
  }
  t.packed = std::move(p);
  return true;
}

float lookup_base_alpha(const Scene& scene, const Material& m, const Vec2f uv_sets[2]) {
  float alpha = m.base_alpha;
  const TextureRef& ref = m.base_color_texture;
  if (ref.present()) {
    const Vec2f uv = transform_uv(ref, uv_sets[ref.texcoord == 1 ? 1 : 0]);
    alpha *= lookup_texture(scene.textures[size_t(ref.texture)], uv)[3];
  }
  return alpha;
}

}  // namespace lr
