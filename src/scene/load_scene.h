// Scene loading entry points shared by the glTF and OBJ loaders and the app.
#pragma once
#include <string>
#include <vector>

#include "io/image_io.h"
#include "scene/scene.h"

namespace lr {

struct LoadOptions {
  // A texture file that cannot be found becomes a warning and a grey (0.5) texture instead
  // of an InputError (--allow-missing-textures).
  bool allow_missing_textures = false;
  // Metres per scene unit (--scene-scale): OBJ has no unit; glTF is in metres, and the
  // scale resizes it (a model in millimetres: 0.001).
  double scene_scale_m = 1.0;
  // OBJ: emitters (Ke) emit from both faces instead of only the front one
  // (--two-sided-emitters), for files that rely on that; glTF says it with doubleSided.
  bool two_sided_emitters = false;
};
using ObjLoadOptions = LoadOptions;

// Dispatches on the extension (case-insensitive): .gltf / .glb -> load_gltf, .obj ->
// load_obj; anything else is an InputError naming the file.
Scene load_scene(const std::string& path, const LoadOptions& options = {});

// Loads a linear lat-long (equirectangular) HDR/EXR environment map into scene.textures,
// points scene.environment.texture at it and returns its index. An 8-bit file is decoded
// from sRGB. Throws InputError naming the file if it cannot be read.
int add_environment_texture(Scene& scene, const std::string& path);

// A decoded image as a Texture, its texels moved in as stored. With `srgb`, integer-format
// colour channels are decoded from sRGB to linear on fetch (alpha stays linear; float
// formats are already linear).
Texture make_texture(LoadedImage image, const std::string& name, bool srgb);

// 1x1 grey (0.5) texture: the fallback for missing files under allow_missing_textures.
Texture make_grey_texture(const std::string& name);

// Each warning given more than once (per face, per usemtl, per primitive) kept once, where it
// first appeared, with " (N times)".
void collapse_repeated_warnings(std::vector<std::string>& warnings);

// Removes degenerate triangles (a repeated index, or zero area relative to the edge lengths)
// from mesh.indices; returns how many were removed.
uint64_t remove_degenerate_triangles(Mesh& mesh);

}  // namespace lr
