#include "scene/load_scene.h"

#include <algorithm>
#include <filesystem>
#include <map>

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

namespace {

// 8-bit texels as few channels as carry information: RGB with R = G = B everywhere becomes
// grey (1 channel, or 2 with alpha), an alpha of 255 everywhere is dropped. Lookups expand
// them back to the same values (glTF's rules for 1 and 2 channels), in a third of the memory.
void drop_redundant_channels(Texture& t) {
  const int ch = t.channels;
  if (ch < 2 || ch > 4) return;
  const size_t n = t.texel_count();
  const bool has_alpha = ch == 2 || ch == 4;
  const int colour = ch >= 3 ? 3 : 1;
  bool grey = colour == 3, opaque = has_alpha;
  for (size_t i = 0; i < n && (grey || opaque); ++i) {
    const uint8_t* p = &t.texels8[i * size_t(ch)];
    grey = grey && p[1] == p[0] && p[2] == p[0];
    opaque = opaque && p[ch - 1] == 255;
  }
  if (!grey && !opaque) return;
  const int out_colour = grey ? 1 : colour, out_ch = out_colour + (has_alpha && !opaque ? 1 : 0);
  std::vector<uint8_t> out(n * size_t(out_ch));
  for (size_t i = 0; i < n; ++i) {
    const uint8_t* p = &t.texels8[i * size_t(ch)];
    uint8_t* q = &out[i * size_t(out_ch)];
    for (int c = 0; c < out_colour; ++c) q[c] = p[c];
    if (out_ch > out_colour) q[out_colour] = p[ch - 1];
  }
  t.texels8 = std::move(out);
  t.channels = out_ch;
}

}  // namespace

Texture make_texture(LoadedImage image, const std::string& name, bool srgb) {
  Texture t;
  t.path = name;
  t.width = image.width;
  t.height = image.height;
  t.channels = image.channels;
  // Integer texels stay as stored; colour ones are decoded from sRGB on every fetch.
  t.srgb = srgb && image.is_8bit_or_16bit;
  t.texels = std::move(image.pixels);
  t.texels8 = std::move(image.pixels8);
  t.texels16 = std::move(image.pixels16);
  if (!t.texels8.empty()) drop_redundant_channels(t);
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
  Texture t = make_texture(read_image(path), path, /*srgb=*/true);
  // Lat-long maps wrap around in longitude and stop at the poles.
  t.wrap_s = WrapMode::Repeat;
  t.wrap_t = WrapMode::ClampToEdge;
  scene.textures.push_back(std::move(t));
  scene.environment.texture = int(scene.textures.size() - 1);
  return scene.environment.texture;
}

void collapse_repeated_warnings(std::vector<std::string>& warnings) {
  std::map<std::string, size_t> count;
  for (const std::string& w : warnings) ++count[w];
  std::vector<std::string> out;
  for (const std::string& w : warnings) {
    auto it = count.find(w);
    if (it == count.end()) continue;  // already kept
    out.push_back(it->second > 1 ? w + " (" + std::to_string(it->second) + " times)" : w);
    count.erase(it);
  }
  warnings = std::move(out);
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
