#include "scene/load_scene.h"

#include <algorithm>
#include <filesystem>

#include "core/error.h"
#include "scene/load_gltf.h"
#include "scene/load_obj.h"
#include "scene/texture.h"

namespace lr {

Scene load_scene(const std::string& path, const LoadOptions& options) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  if (ext == ".gltf" || ext == ".glb") return load_gltf(path, options);
  if (ext == ".obj") return load_obj(path, options);
  throw InputError(FileLoc{path}, "unknown scene format " + quote_input(ext) + " (expected .gltf, .glb or .obj)");
}

Texture make_texture(const LoadedImage& image, const std::string& name, bool srgb) {
  Texture t;
  t.path = name;
  t.width = image.width;
  t.height = image.height;
  t.channels = image.channels;
  t.texels = image.pixels;
  if (srgb && image.is_8bit_or_16bit) {
    // Colour channels: RGB, or the grey channel of a 1- or 2-channel image.
    const int colour = image.channels >= 3 ? 3 : 1;
    const size_t n = size_t(image.width) * size_t(image.height);
    for (size_t i = 0; i < n; ++i)
      for (int c = 0; c < colour; ++c) {
        float& v = t.texels[i * size_t(image.channels) + size_t(c)];
        v = srgb_to_linear(v);
      }
  }
  if (image.is_8bit_or_16bit) pack_texels(t, image.pixels);
  return t;
}

Texture make_grey_texture(const std::string& name) {
  Texture t;
  t.path = name;
  t.width = t.height = 1;
  t.channels = 3;
  t.texels = {0.5f, 0.5f, 0.5f};
  return t;
}

int add_environment_texture(Scene& scene, const std::string& path) {
  const LoadedImage image = read_image(path);
  Texture t = make_texture(image, path, /*srgb=*/true);
  // Lat-long maps wrap around in longitude and stop at the poles.
  t.wrap_s = WrapMode::Repeat;
  t.wrap_t = WrapMode::ClampToEdge;
  scene.textures.push_back(std::move(t));
  scene.environment.texture = int(scene.textures.size() - 1);
  return scene.environment.texture;
}

uint64_t remove_degenerate_triangles(Mesh& mesh) {
  std::vector<uint32_t>& idx = mesh.indices;
  size_t kept = 0;
  for (size_t t = 0; t + 2 < idx.size(); t += 3) {
    const uint32_t a = idx[t], b = idx[t + 1], c = idx[t + 2];
    bool degenerate = a == b || b == c || a == c;
    if (!degenerate) {
      const Vec3d p0 = vec_cast<double>(mesh.positions[a]);
      const Vec3d e1 = vec_cast<double>(mesh.positions[b]) - p0, e2 = vec_cast<double>(mesh.positions[c]) - p0;
      // |e1 x e2| = |e1||e2| sin(angle): below float resolution the triangle has no area.
      degenerate = length(cross(e1, e2)) <= 1e-7 * length(e1) * length(e2);
    }
    if (!degenerate) {
      idx[kept++] = a;
      idx[kept++] = b;
      idx[kept++] = c;
    }
  }
  const uint64_t removed = (idx.size() - kept) / 3;
  idx.resize(kept);
  return removed;
}

}  // namespace lr
