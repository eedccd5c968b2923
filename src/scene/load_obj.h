// Wavefront OBJ + MTL into a Scene (tinyobjloader).
#pragma once
#include <string>

#include "scene/load_scene.h"
#include "scene/scene.h"

namespace lr {

// Polygons are triangulated; each (shape, material) pair becomes one Mesh named
// "shape/material", placed once with world_from_object = scale(options.scene_scale_m).
// MTL: Kd -> base colour, map_Kd -> base colour texture (sRGB, multiplied by Kd as the MTL
// spec says), Ke -> emission, map_Ke -> emissive texture (sRGB); Ks/Ns -> roughness
// sqrt(sqrt(2 / (Ns + 2))), metallic 0 (see load_obj.cpp); Pr/Pm, when given, directly.
// d / map_d (dissolve) are not supported. Texture options -s / -o become the uv transform.
// Texture paths may use Windows separators. OBJ v = 0 is the bottom row; v is flipped to
// glTF's convention on load. OBJ has no camera.
Scene load_obj(const std::string& path, const ObjLoadOptions& options = {});

}  // namespace lr
