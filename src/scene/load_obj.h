// Wavefront OBJ + MTL into a Scene (tinyobjloader).
#pragma once
#include <string>
#include <string_view>

#include "scene/load_scene.h"
#include "scene/scene.h"

namespace lr {

// Polygons are triangulated; each (shape, material) pair becomes one Mesh named
// "shape/material", placed once with world_from_object = scale(options.scene_scale_m).
// MTL: Kd -> base colour, map_Kd -> base colour texture (sRGB, multiplied by Kd as the MTL
// spec says), Ks/Ns -> roughness sqrt(sqrt(2 / (Ns + 2))) (Blinn-Phong exponent to Beckmann
// slope, Walter et al. 2007 eq. 33; see load_obj.cpp), metallic 0; Pr/Pm, when given,
// directly. illum 3 and 5: a perfect mirror of reflectance Ks (metallic 1, roughness 0);
// illum 4, 6 and 7: clear solid glass of index Ni (1.5 when absent) tinted by Tf (white when
// absent), roughness 0; Pr roughens either; Ns does not (it describes the Phong highlight,
// not the ray-traced term). Ke -> emission from the front face only (counter-clockwise
// winding), or both faces with options.two_sided_emitters; map_Ke -> emissive texture
// (sRGB). d / map_d (dissolve) are not supported. Texture options -s / -o become the uv
// transform. Texture paths may use Windows separators. OBJ v = 0 is the bottom row; v is
// flipped to glTF's convention on load. OBJ has no camera.
// Errors name the line (file:line:col): a coordinate that is not a finite number, a face
// index out of range; a normal index out of range is a warning and that corner uses the
// geometric normal. Only regular files are read (the OBJ, its MTL files, textures).
Scene load_obj(const std::string& path, const ObjLoadOptions& options = {});
// The same from text in memory; `mtl_text` answers every `mtllib` line and `path` names the
// scene in messages (textures are looked up next to it).
Scene load_obj_from_memory(std::string_view obj_text, std::string_view mtl_text, const std::string& path,
                           const ObjLoadOptions& options = {});

}  // namespace lr
