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

std::array<float, 4> fetch(const Texture& t, int x, int y) {
  const float* p = &t.texels[(size_t(y) * size_t(t.width) + size_t(x)) * size_t(t.channels)];
  switch (t.channels) {
    case 1: return {p[0], p[0], p[0], 1.0f};
    case 2: return {p[0], p[0], p[0], p[1]};
    case 3: return {p[0], p[1], p[2], 1.0f};
    default: return {p[0], p[1], p[2], p[3]};
  }
}

}  // namespace

std::array<float, 4> lookup_texture(const Texture& t, Vec2f uv) {
  if (t.width <= 0 || t.height <= 0 || t.texels.empty()) return {0.5f, 0.5f, 0.5f, 1.0f};
  // Texel centres sit at (i + 0.5) / n.
  const float fx = uv.x * float(t.width) - 0.5f;
  const float fy = uv.y * float(t.height) - 0.5f;
  if (!std::isfinite(fx) || !std::isfinite(fy)) return fetch(t, 0, 0);
  if (t.nearest) {
    const int x = wrap_index(int(std::floor(fx + 0.5f)), t.width, t.wrap_s);
    const int y = wrap_index(int(std::floor(fy + 0.5f)), t.height, t.wrap_t);
    return fetch(t, x, y);
  }
  const float x0f = std::floor(fx), y0f = std::floor(fy);
  const float ax = fx - x0f, ay = fy - y0f;
  const int x0 = wrap_index(int(x0f), t.width, t.wrap_s), x1 = wrap_index(int(x0f) + 1, t.width, t.wrap_s);
  const int y0 = wrap_index(int(y0f), t.height, t.wrap_t), y1 = wrap_index(int(y0f) + 1, t.height, t.wrap_t);
  const auto a = fetch(t, x0, y0), b = fetch(t, x1, y0), c = fetch(t, x0, y1), d = fetch(t, x1, y1);
  std::array<float, 4> r;
  for (int i = 0; i < 4; ++i)
    r[i] = (1 - ay) * ((1 - ax) * a[i] + ax * b[i]) + ay * ((1 - ax) * c[i] + ax * d[i]);
  return r;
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
