// Texture lookups shared by the accelerator (alpha mask) and the renderer (materials).
// uv follows glTF: (0, 0) is the top-left corner of the image (first stored row); the OBJ
// loader flips v on load so that every Scene uses this convention.
#pragma once
#include <array>

#include "core/vec.h"
#include "scene/scene.h"

namespace lr {

// KHR_texture_transform: uv' = M * (u, v, 1).
inline Vec2f transform_uv(const TextureRef& ref, Vec2f uv) {
  const float* m = ref.uv_transform;
  return {m[0] * uv.x + m[1] * uv.y + m[2], m[3] * uv.x + m[4] * uv.y + m[5]};
}

// RGBA at uv with the texture's wrap modes, bilinear (or nearest when the sampler says so).
// Fewer than four channels expand as glTF does: 1 = grey, 2 = grey + alpha, 3 = RGB; a
// missing alpha reads 1.
std::array<float, 4> lookup_texture(const Texture& texture, Vec2f uv);

// One texel as linear RGBA (integer texels decoded, fewer channels expanded as above).
std::array<float, 4> fetch_texel(const Texture& texture, int x, int y);

// Mean linear RGB over all texels (the power of a textured emitter).
Rgb mean_texel(const Texture& texture);

// The alpha used by alpha masking: base_alpha times the base colour texture's alpha and the
// alpha texture's value at uv (uv before the texture transform; the transform is applied here).
float lookup_base_alpha(const Scene& scene, const Material& material, const Vec2f uv_sets[2]);

}  // namespace lr
