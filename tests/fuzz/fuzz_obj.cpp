// Fuzz target: Wavefront OBJ + MTL through the renderer's OBJ loader (load_obj_from_memory:
// the line checks, tinyobjloader, the conversion). The input is the OBJ text, optionally
// followed by a NUL byte and the MTL text that answers every `mtllib`. Textures resolve
// against a folder that does not exist (grey fallbacks).
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "core/error.h"
#include "scene/load_obj.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace lr;
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  const size_t nul = bytes.find('\0');
  const std::string_view obj = bytes.substr(0, nul);
  const std::string_view mtl = nul == std::string_view::npos ? std::string_view() : bytes.substr(nul + 1);
  try {
    LoadOptions options;
    options.allow_missing_textures = true;
    const Scene scene = load_obj_from_memory(obj, mtl, "/nonexistent-lensrender-fuzz/scene.obj", options);
    for (const Mesh& mesh : scene.meshes) {
      for (const uint32_t i : mesh.indices)
        if (i >= mesh.positions.size()) std::abort();
      for (const Vec3f& p : mesh.positions)
        if (!(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z))) std::abort();
    }
  } catch (const InputError&) {
  }
  return 0;
}
