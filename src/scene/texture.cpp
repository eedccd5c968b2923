#include "scene/texture.h"

#include <cmath>

namespace lr {
namespace {

// Texel index for an integer coordinate under a wrap mode. The lookups pass coordinates
// already reduced to about one period (reduce_to_period), so one conditional add or
// subtract wraps them: integer division, dozens of cycles, is left for anything else.
int wrap_index(int i, int n, WrapMode mode) {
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

// A packed texel (PackedTexels); B = bytes per texel.
template <int B>
std::array<float, 4> fetch_packed(const Texture& t, int x, int y) {
  const uint8_t* p = &t.packed.bytes[(size_t(y) * size_t(t.width) + size_t(x)) * size_t(B)];
  const auto& l = t.packed.levels;
  if constexpr (B == 1) return {l[0][p[0]], l[1][p[0]], l[2][p[0]], l[3][0]};
  if constexpr (B == 2) return {l[0][p[0]], l[1][p[0]], l[2][p[0]], l[3][p[1]]};
  if constexpr (B == 3) return {l[0][p[0]], l[1][p[1]], l[2][p[2]], l[3][0]};
  return {l[0][p[0]], l[1][p[1]], l[2][p[2]], l[3][p[3]]};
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
  switch (t.packed.bytes_per_texel) {
    case 1: return finite ? filtered_lookup<fetch_packed<1>>(t, fx, fy) : fetch_packed<1>(t, 0, 0);
    case 2: return finite ? filtered_lookup<fetch_packed<2>>(t, fx, fy) : fetch_packed<2>(t, 0, 0);
    case 3: return finite ? filtered_lookup<fetch_packed<3>>(t, fx, fy) : fetch_packed<3>(t, 0, 0);
    case 4: return finite ? filtered_lookup<fetch_packed<4>>(t, fx, fy) : fetch_packed<4>(t, 0, 0);
    default: break;  // not packed
  }
  switch (t.channels) {
    case 1: return finite ? filtered_lookup<fetch<1>>(t, fx, fy) : fetch<1>(t, 0, 0);
    case 2: return finite ? filtered_lookup<fetch<2>>(t, fx, fy) : fetch<2>(t, 0, 0);
    case 3: return finite ? filtered_lookup<fetch<3>>(t, fx, fy) : fetch<3>(t, 0, 0);
    default: return finite ? filtered_lookup<fetch<4>>(t, fx, fy) : fetch<4>(t, 0, 0);
  }
}

bool pack_texels(Texture& t, std::span<const float> file_values) {
  t.packed = {};
  const int ch = t.channels;
  const size_t n = size_t(t.width) * size_t(t.height);
  if (ch < 1 || ch > 4 || n == 0 || t.texels.size() != n * size_t(ch) || file_values.size() != t.texels.size())
    return false;
  // Stored channel feeding RGBA channel c (-1: none, alpha reads 1): grey feeds R, G and B.
  auto source_of = [ch](int c) { return ch <= 2 ? (c < 3 ? 0 : (ch == 2 ? 1 : -1)) : (c < ch ? c : -1); };
  PackedTexels p;
  std::array<std::array<bool, 256>, 4> seen{};
  std::vector<uint32_t> words(n);  // byte c: the level of RGBA channel c
  bool grey = true, alpha_constant = true;
  for (int c = 0; c < 4; ++c)
    if (source_of(c) < 0) p.levels[size_t(c)][0] = 1.0f;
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
    words[i] = word;
    const uint32_t r = word & 0xffu;
    grey = grey && ((word >> 8) & 0xffu) == r && ((word >> 16) & 0xffu) == r;
    alpha_constant = alpha_constant && (word >> 24) == (words[0] >> 24);
  }
  if (alpha_constant) p.levels[3][0] = p.levels[3][words[0] >> 24];
  p.bytes_per_texel = (grey ? 1 : 3) + (alpha_constant ? 0 : 1);
  p.bytes.resize(n * size_t(p.bytes_per_texel));
  for (size_t i = 0; i < n; ++i) {
    uint8_t* out = &p.bytes[i * size_t(p.bytes_per_texel)];
    const uint32_t w = words[i];
    int b = 0;
    for (int c = 0; c < (grey ? 1 : 3); ++c) out[b++] = uint8_t((w >> (8 * c)) & 0xffu);
    if (!alpha_constant) out[b] = uint8_t(w >> 24);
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
