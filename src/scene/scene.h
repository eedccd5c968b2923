// Plain scene data, filled by load_gltf / load_obj, consumed by the accelerator and the
// renderer. World units are metres; +Y up (glTF).
#pragma once
#include <algorithm>
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/transform.h"
#include "core/vec.h"

namespace lr {

enum class WrapMode : unsigned char { Repeat, ClampToEdge, MirroredRepeat };

// A texture, its texels kept as the file stored them so that a model's textures cost what
// its image files decode to: 8-bit files stay 8-bit (texels8), 16-bit files 16-bit
// (texels16), decoded on every fetch through tables (scene/texture.h) -- with `srgb`, the
// colour channels (RGB, or the grey of a 1- or 2-channel image) from sRGB to linear, alpha
// and non-colour textures linear. Float files, and textures built in code, hold linear
// floats (texels). Exactly one of the three is filled; row-major, top row first,
// `channels` values per texel.
struct Texture {
  std::string path;  // for messages; "<embedded>" for data URIs and .glb buffers
  int width = 0, height = 0, channels = 0;
  std::vector<float> texels;
  std::vector<uint8_t> texels8;
  std::vector<uint16_t> texels16;
  bool srgb = false;
  WrapMode wrap_s = WrapMode::Repeat, wrap_t = WrapMode::Repeat;
  bool nearest = false;  // glTF sampler filter NEAREST
  size_t texel_count() const { return size_t(width) * size_t(height); }
  size_t memory_bytes() const {
    return texels.size() * sizeof(float) + texels8.size() + texels16.size() * sizeof(uint16_t);
  }
};

// A material's reference to a texture, with KHR_texture_transform.
struct TextureRef {
  int texture = -1;  // index into Scene::textures; -1 = none
  int texcoord = 0;  // TEXCOORD_n set
  // uv' = M * (u, v, 1): rows (m00 m01 m02), (m10 m11 m12).
  float uv_transform[6] = {1, 0, 0, 0, 1, 0};
  bool present() const { return texture >= 0; }
};

enum class AlphaMode : unsigned char { Opaque, Mask, Blend };

// glTF 2.0 metallic-roughness; OBJ's Kd/Ks/Ns/Ke are converted into it.
struct Material {
  std::string name;
  Rgb base_color{0.8f, 0.8f, 0.8f};
  float base_alpha = 1;
  TextureRef base_color_texture;  // sRGB
  float metallic = 0;
  float roughness = 1;
  TextureRef metallic_roughness_texture;  // G = roughness, B = metallic (linear)
  TextureRef roughness_texture;  // R = roughness (MTL map_Pr), multiplies the roughness
  TextureRef metallic_texture;   // R = metallic (MTL map_Pm), multiplies the metallic
  // KHR_materials_specular specularFactor: strength of the dielectric specular layer.
  // 0 = pure Lambertian (OBJ materials without Ks; the furnace tests' white diffuse).
  float specular = 1;
  TextureRef specular_texture;  // A multiplies `specular` (glTF specularTexture)
  // KHR_materials_specular specularColorFactor (MTL: Ks of a reflective layer): the layer's
  // normal-incidence reflectance is min(f0(ior) * specular_color, 1) per channel.
  Rgb specular_color{1, 1, 1};
  TextureRef specular_color_texture;  // sRGB; RGB multiplies specular_color
  Rgb emissive{0, 0, 0};                  // already multiplied by KHR_materials_emissive_strength
  TextureRef emissive_texture;            // sRGB
  AlphaMode alpha_mode = AlphaMode::Opaque;
  // Coverage texture besides the base colour's alpha (MTL map_d): its alpha channel when it
  // has one, else its grey value, multiplies base_alpha.
  TextureRef alpha_texture;
  float alpha_cutoff = 0.5f;
  // glTF doubleSided: false: the camera does not see the back faces (they are opaque to
  // every other ray: Accel's Visibility), except on glass, whose inside the path must reach.
  bool double_sided = true;
  // Emission leaves the back face too only when double_sided && emits_both_sides (glTF:
  // doubleSided; OBJ: --two-sided-emitters); otherwise only the front, the side the winding
  // order makes counter-clockwise.
  bool emits_both_sides = true;
  // Glass (KHR_materials_transmission, MTL illum 4-7): the share of the dielectric that
  // transmits, times the R channel of transmission_texture (linear).
  float transmission = 0;
  TextureRef transmission_texture;
  // The colour the glass share transmits when it is not the base colour (glTF tints by the
  // base colour: unset; MTL: Tf, while Kd colours the opaque share that d leaves).
  std::optional<Rgb> transmission_tint;
  // KHR_materials_ior, MTL Ni; also sets the dielectric layer's F0. 0 (KHR_materials_ior's
  // spelling of infinity, for specular-glossiness conversions) makes that F0 1.
  float ior = 1.5f;
  // false (KHR_materials_volume with thicknessFactor > 0, MTL glass): a solid bounded by the
  // mesh, refracting at its surface and absorbing inside by Beer-Lambert with
  // sigma_a = -ln(attenuation_color) / attenuation_distance_m. true: a glass surface without
  // inside (transmission leaves straight through), the glTF default.
  bool thin_walled = true;
  Rgb attenuation_color{1, 1, 1};
  float attenuation_distance_m = 3.0e38f;  // "infinite": no absorption
  bool is_glass() const { return transmission > 0; }
  bool is_emissive() const { return emissive.x > 0 || emissive.y > 0 || emissive.z > 0; }
};

// Triangles in object space, one material.
struct Mesh {
  std::string name;
  std::vector<Vec3f> positions;
  std::vector<Vec3f> normals;               // empty or one per position
  std::vector<Vec2f> texcoords[2];          // TEXCOORD_0, TEXCOORD_1; empty or one per position
  // glTF COLOR_0 / OBJ `v x y z r g b`: linear RGB multiplying the base colour; empty or one
  // per position. color_alphas: COLOR_0's alpha (multiplies the base alpha); empty unless
  // the file gave RGBA with some alpha below 1.
  std::vector<Rgb> colors;
  std::vector<float> color_alphas;
  std::vector<uint32_t> indices;            // 3 per triangle, degenerate triangles removed
  int material = -1;                        // -1 = default grey diffuse
};

// A mesh placed in the world. Meshes used once are baked (identity transform) or instanced;
// the accelerator decides.
struct MeshInstance {
  int mesh = -1;
  Mat4 world_from_object;
  int object = -1;  // the objectId AOV: the glTF node placing it, the OBJ shape (Scene::object_names)
};

struct PunctualLight {
  enum class Type : unsigned char { Point, Spot, Directional };
  std::string name;
  Type type = Type::Point;
  Rgb color{1, 1, 1};
  float intensity = 1;  // point/spot: candela (W/sr in our radiometric units); directional: lux (W/m^2)
  Vec3f position;       // world
  Vec3f direction{0, 0, -1};  // world, the direction light travels
  float inner_cone_rad = 0, outer_cone_rad = 0.785398163f;
  float range = 0;      // 0 = infinite
};

// Environment light: constant radiance, or a lat-long (equirectangular) image times scale.
struct Environment {
  Rgb constant{0, 0, 0};
  int texture = -1;   // index into Scene::textures; lat-long, +Y up, u = 0 at -Z, increasing toward +X
  float scale = 1;
  bool present() const { return texture >= 0 || constant.x > 0 || constant.y > 0 || constant.z > 0; }
};

// A camera from the scene file (film centre at the origin, looking down -Z, +Y up).
struct CameraPlacement {
  std::string name;         // the node's name, else the camera's, else "camera N"
  std::string camera_name;  // glTF: the camera object's own name ("" when it has none)
  Mat4 world_from_camera;
  float yfov_rad = 0;      // glTF perspective yfov, informational: the lens replaces the projection
  float aspect_ratio = 0;  // 0 = unspecified
};

struct SceneStats {
  uint64_t triangles = 0;
  uint64_t degenerate_triangles_skipped = 0;
};

struct Scene {
  std::string path;
  std::vector<Mesh> meshes;
  std::vector<MeshInstance> instances;
  std::vector<Material> materials;
  std::vector<Texture> textures;
  std::vector<PunctualLight> lights;
  std::vector<CameraPlacement> cameras;
  // Names of the objects MeshInstance::object counts: glTF nodes (by node index), OBJ shapes.
  std::vector<std::string> object_names;
  Environment environment;
  SceneStats stats;
  std::vector<std::string> warnings;  // printed by the app before rendering
  // Every file the loader read besides `path`, once each, in the order read: glTF buffers
  // and images, OBJ material libraries and textures (the run identity hashes them, so that a
  // texture changed between shards is noticed).
  std::vector<std::string> files_read;
  void note_file_read(const std::string& file) {
    if (std::find(files_read.begin(), files_read.end(), file) == files_read.end()) files_read.push_back(file);
  }
};

}  // namespace lr
