// Fuzz target: a .gltf or .glb file's bytes through the glTF loader the renderer uses
// (load_gltf_from_memory: tinygltf, buffers, data URIs, images decoded by OpenImageIO,
// every validation). External files resolve against a folder that does not exist, and
// missing textures are warnings. Then the invariants the accelerator asserts are checked:
// a scene the loader accepts must be one the renderer can build.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "core/error.h"
#include "scene/load_gltf.h"

namespace {

void check(bool ok) {
  if (!ok) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace lr;
  try {
    LoadOptions options;
    options.allow_missing_textures = true;
    const Scene scene = load_gltf_from_memory(std::string_view(reinterpret_cast<const char*>(data), size),
                                              "/nonexistent-lensrender-fuzz/scene.gltf", options);
    for (const MeshInstance& inst : scene.instances) {
      check(inst.mesh >= 0 && size_t(inst.mesh) < scene.meshes.size());
      check(inst.world_from_object.is_finite());
    }
    for (const Mesh& mesh : scene.meshes) {
      for (const uint32_t i : mesh.indices) check(i < mesh.positions.size());
      for (const Vec3f& p : mesh.positions) check(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z));
      check(mesh.material < int(scene.materials.size()));
    }
    for (const Material& m : scene.materials) check(is_finite(m.emissive) && is_finite(m.base_color));
  } catch (const InputError&) {
  }
  return 0;
}
