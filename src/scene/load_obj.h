// Wavefront OBJ + MTL into a Scene (tinyobjloader).
#pragma once
#include <string>
#include <string_view>

#include "scene/load_scene.h"
#include "scene/scene.h"

namespace lr {

// Polygons are triangulated; each (shape, material) pair becomes one Mesh named
// "shape/material", placed once with world_from_object = scale(options.scene_scale_m).
// MTL as Blender's and 3ds Max's importers read it (the table in docs/scenes.md): Kd -> base
// colour; Ks/Ns -> roughness sqrt(sqrt(2 / (Ns + 2))) (Blinn-Phong exponent to Beckmann slope,
// Walter et al. 2007 eq. 33; see load_obj.cpp); Pr/Pm, when given, directly. illum 3 and 5: a
// perfect mirror of reflectance Ks. illum 4, 6 and 7: a smooth reflective layer of colour Ks
// over Kd, and clear solid glass of index Ni tinted by Tf covering 1 - d only when d < 1 or
// when Tf comes with a real index (Ni > 1). d < 1 on anything else is coverage (blended).
// A texture replaces its colour (map_Kd -> Kd, map_Ks -> Ks, map_Ke -> Ke); map_d is
// coverage, map_Pr/map_Pm roughness/metallic; bump, norm, disp, map_Ns, map_Ka, refl and map_Ps
// are reported in one warning per key. Ke -> emission from the front face only
// (counter-clockwise winding), or both faces with options.two_sided_emitters. Texture options
// -s / -o become the uv transform. Texture paths may use Windows separators. OBJ v = 0 is the
// bottom row; v is flipped to glTF's convention on load. OBJ has no camera.
// Errors name the line (file:line:col): a coordinate that is not a finite number, a face
// index out of range; a normal index out of range is a warning and that corner uses the
// geometric normal. Only regular files are read (the OBJ, its MTL files, textures).
Scene load_obj(const std::string& path, const ObjLoadOptions& options = {});
// The same from text in memory; `mtl_text` answers every `mtllib` line and `path` names the
// scene in messages (textures are looked up next to it).
Scene load_obj_from_memory(std::string_view obj_text, std::string_view mtl_text, const std::string& path,
                           const ObjLoadOptions& options = {});

}  // namespace lr
