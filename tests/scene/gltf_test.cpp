// glTF loading: the three file forms, transforms, cameras, materials and extensions, and
// every malformed input tinygltf accepts but we must reject. Expected values are worked out
// by hand from the glTF 2.0 specification.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "core/error.h"
#include "io/image_io.h"
#include "scene/accel.h"
#include "scene/load_gltf.h"
#include "scene/texture.h"
#include "gltf_builder.h"
#include "temp_dir.h"

namespace lr {
namespace {

using test::GltfBuilder;
using test::TempDir;
using test::k_float;
using test::k_ubyte;
using test::k_uint;
using test::k_ushort;

// Unit quad in z = 0 with normals, uvs and 16-bit indices.
GltfBuilder quad_builder() {
  GltfBuilder b;
  const int pos = b.add_floats({0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0}, "VEC3", 3);
  const int nrm = b.add_floats({0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1}, "VEC3", 3);
  const int uv = b.add_floats({0, 1, 1, 1, 1, 0, 0, 0}, "VEC2", 2);
  const std::vector<uint16_t> idx = {0, 1, 2, 0, 2, 3};
  const int ind = b.add_accessor(b.add_view(idx), k_ushort, 6, "SCALAR");
  b.materials.push_back(R"({"name":"red","pbrMetallicRoughness":{"baseColorFactor":[0.8,0.1,0.1,1],"metallicFactor":0.25,"roughnessFactor":0.5}})");
  b.add_mesh("quad", "\"POSITION\":" + std::to_string(pos) + ",\"NORMAL\":" + std::to_string(nrm) +
                         ",\"TEXCOORD_0\":" + std::to_string(uv), ind, 0);
  b.add_node(R"("name":"q","mesh":0)");
  return b;
}

void expect_quad(const Scene& s) {
  ASSERT_EQ(s.meshes.size(), 1u);
  ASSERT_EQ(s.instances.size(), 1u);
  const Mesh& m = s.meshes[0];
  EXPECT_EQ(m.name, "quad");
  ASSERT_EQ(m.indices.size(), 6u);
  ASSERT_EQ(m.positions.size(), 4u);
  // Vertices are renumbered in first-use order, which here is the file's order.
  EXPECT_EQ(m.positions[2], (Vec3f{1, 1, 0}));
  EXPECT_EQ(m.normals[3], (Vec3f{0, 0, 1}));
  EXPECT_EQ(m.texcoords[0][1].x, 1);
  EXPECT_EQ(m.texcoords[0][1].y, 1);
  EXPECT_EQ(m.indices, (std::vector<uint32_t>{0, 1, 2, 0, 2, 3}));
  ASSERT_EQ(s.materials.size(), 1u);
  EXPECT_EQ(m.material, 0);
  EXPECT_FLOAT_EQ(s.materials[0].base_color.x, 0.8f);
  EXPECT_FLOAT_EQ(s.materials[0].metallic, 0.25f);
  EXPECT_FLOAT_EQ(s.materials[0].roughness, 0.5f);
  EXPECT_EQ(s.stats.triangles, 2u);
}

// Full precision for JSON numbers.
std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string error_of(const std::string& path, const LoadOptions& options = {}) {
  try {
    load_gltf(path, options);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

bool has_warning(const Scene& s, const std::string& text) {
  for (const auto& w : s.warnings)
    if (w.find(text) != std::string::npos) return true;
  return false;
}

TEST(Gltf, LoadsExternalBufferEmbeddedDataUriAndGlb) {
  TempDir dir("forms");
  const GltfBuilder b = quad_builder();
  b.write_gltf(dir.file("ext.gltf"), "ext data.bin");  // a space: the URI is percent-encoded below
  {
    // Percent-encoded URI for the file name with a space.
    std::string j = b.json("ext%20data.bin");
    std::ofstream(dir.file("ext.gltf")) << j;
  }
  b.write_embedded(dir.file("emb.gltf"));
  b.write_glb(dir.file("bin.glb"));
  for (const char* f : {"ext.gltf", "emb.gltf", "bin.glb"}) {
    SCOPED_TRACE(f);
    const Scene s = load_gltf(dir.file(f));
    expect_quad(s);
  }
}

TEST(Gltf, ChildUnderTranslatedRotatedParentLandsWhereExpected) {
  TempDir dir("nodes");
  GltfBuilder b;
  const int pos = b.add_floats({1, 0, 0, 1, 1, 0, 1, 0, 1}, "VEC3", 3);
  b.add_mesh("tri", "\"POSITION\":" + std::to_string(pos));
  // Parent: T(1, 2, 3) R(90 deg about +z). Child: column-major matrix = T(1, 0, 0) S(2).
  const double h = std::sqrt(0.5);
  b.add_node("\"name\":\"parent\",\"children\":[1],\"translation\":[1,2,3],\"rotation\":[0,0," + num(h) + "," +
             num(h) + "]");
  b.add_node(R"("name":"child","mesh":0,"matrix":[2,0,0,0, 0,2,0,0, 0,0,2,0, 1,0,0,1])", false);
  b.write_gltf(dir.file("n.gltf"), "n.bin");
  const Scene s = load_gltf(dir.file("n.gltf"));
  ASSERT_EQ(s.instances.size(), 1u);
  // Vertex (1, 0, 0): child -> (3, 0, 0); rotate 90 deg about z -> (0, 3, 0); translate -> (1, 5, 3).
  const Vec3d p = s.instances[0].world_from_object.apply_point({1, 0, 0});
  EXPECT_NEAR(p.x, 1, 1e-6);
  EXPECT_NEAR(p.y, 5, 1e-6);
  EXPECT_NEAR(p.z, 3, 1e-6);
  // All three vertices: child (3,0,0),(3,2,0),(3,0,2) -> rotated (0,3,0),(-2,3,0),(0,3,2) ->
  // translated (1,5,3),(-1,5,3),(1,5,5): a triangle in the plane y = 5, found by rays down -y.
  Accel accel(s);
  const Ray3f down{{0.5f, 10, 3.4f}, {0, -1, 0}};
  const auto hit = accel.intersect(down);
  ASSERT_TRUE(hit);
  const SurfaceInteraction si = accel.interaction(down, *hit);
  EXPECT_NEAR(si.position.y, 5, 1e-5);
  EXPECT_NEAR(hit->t, 5, 1e-5);
  EXPECT_FALSE(accel.intersect({{-0.5f, 10, 4.8f}, {0, -1, 0}}));  // outside the hypotenuse z = x + 4
}

TEST(Gltf, CameraNodeGivesPoseWithoutScale) {
  TempDir dir("camera");
  GltfBuilder b = quad_builder();
  b.cameras.push_back(R"({"type":"perspective","name":"cam","perspective":{"yfov":0.6,"znear":0.1,"aspectRatio":1.5}})");
  // Camera at (0, 1, 5) turned 30 deg about +y, under a parent scaled by 3.
  const double a = 30 * std::numbers::pi / 180;
  b.add_node("\"name\":\"rig\",\"scale\":[3,3,3],\"children\":[2]");
  b.add_node("\"name\":\"main camera\",\"camera\":0,\"translation\":[0,0.5,2],\"rotation\":[0," +
                 num(std::sin(a / 2)) + ",0," + num(std::cos(a / 2)) + "]",
             false);
  b.write_glb(dir.file("c.glb"));
  const Scene s = load_gltf(dir.file("c.glb"));
  ASSERT_EQ(s.cameras.size(), 1u);
  const CameraPlacement& c = s.cameras[0];
  EXPECT_EQ(c.name, "main camera");
  EXPECT_NEAR(c.yfov_rad, 0.6f, 1e-6);
  EXPECT_NEAR(c.aspect_ratio, 1.5f, 1e-6);
  const Vec3d origin = c.world_from_camera.apply_point({0, 0, 0});
  EXPECT_NEAR(origin.x, 0, 1e-9);
  EXPECT_NEAR(origin.y, 1.5, 1e-9);  // parent scale applies to the position
  EXPECT_NEAR(origin.z, 6, 1e-9);
  // Looking down -Z rotated 30 deg about +y: (-sin a, 0, -cos a); unit length (scale removed).
  const Vec3d view = c.world_from_camera.apply_vector({0, 0, -1});
  EXPECT_NEAR(view.x, -std::sin(a), 1e-9);
  EXPECT_NEAR(view.y, 0, 1e-9);
  EXPECT_NEAR(view.z, -std::cos(a), 1e-9);
  const Vec3d up = c.world_from_camera.apply_vector({0, 1, 0});
  EXPECT_NEAR(length(up), 1, 1e-9);
  EXPECT_NEAR(c.world_from_camera.determinant3x3(), 1, 1e-9);
  // The quad (x, y in [0, 1], z = 0) seen along the camera axis from a camera placed on it.
}

TEST(Gltf, CameraAxisHitsObjectOnIt) {
  TempDir dir("camaxis");
  GltfBuilder b = quad_builder();
  b.cameras.push_back(R"({"type":"perspective","perspective":{"yfov":0.5,"znear":0.1}})");
  // Camera at (0.5, 0.5, 4) looking at the quad's centre (0.5, 0.5, 0): identity rotation.
  b.add_node(R"("name":"cam","camera":0,"translation":[0.5,0.5,4])");
  b.write_embedded(dir.file("a.gltf"));
  const Scene s = load_gltf(dir.file("a.gltf"));
  ASSERT_EQ(s.cameras.size(), 1u);
  const Vec3f o = vec_cast<float>(s.cameras[0].world_from_camera.apply_point({0, 0, 0}));
  const Vec3f d = vec_cast<float>(s.cameras[0].world_from_camera.apply_vector({0, 0, -1}));
  Accel accel(s);
  const auto hit = accel.intersect({o, d});
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->t, 4, 1e-5);
}

TEST(Gltf, TextureTransformSamplerAndSrgbDecoding) {
  TempDir dir("textures");
  // 2x1 PNG: left texel sRGB code 188 (linear 0.5029), right code 0, alpha 255.
  ImageRgb img(2, 1);
  img.at(0, 0) = {0.5f, 0.5f, 0.5f};
  img.at(1, 0) = {0, 0, 0};
  write_image_srgb(dir.file("tex.png"), img, 1.0f);
  GltfBuilder b = quad_builder();
  b.images.push_back(R"({"uri":"tex.png"})");
  b.samplers.push_back(R"({"magFilter":9728,"wrapS":33071,"wrapT":33648})");
  b.textures.push_back(R"({"source":0,"sampler":0})");
  b.materials[0] = R"({"name":"t","pbrMetallicRoughness":{"baseColorTexture":{"index":0,"extensions":{"KHR_texture_transform":{"offset":[0.5,0],"rotation":1.5707963267948966,"scale":[2,3],"texCoord":1}}},"metallicRoughnessTexture":{"index":0}},"alphaMode":"MASK","alphaCutoff":0.3,"doubleSided":true})";
  b.extensions_used = {"KHR_texture_transform"};
  b.write_gltf(dir.file("t.gltf"), "t.bin");
  const Scene s = load_gltf(dir.file("t.gltf"));
  const Material& m = s.materials[0];
  ASSERT_TRUE(m.base_color_texture.present());
  EXPECT_EQ(m.base_color_texture.texcoord, 1);
  // Spec: scale (1, 0) -> (2, 0); rotate by [cos sin; -sin cos] -> (0, -2); offset -> (0.5, -2).
  const Vec2f uv = transform_uv(m.base_color_texture, {1, 0});
  EXPECT_NEAR(uv.x, 0.5f, 1e-6);
  EXPECT_NEAR(uv.y, -2.0f, 1e-6);
  const Vec2f uv2 = transform_uv(m.base_color_texture, {0, 1});  // (0, 3) -> (3, 0) -> (3.5, 0)
  EXPECT_NEAR(uv2.x, 3.5f, 1e-6);
  EXPECT_NEAR(uv2.y, 0.0f, 1e-6);
  const Texture& colour = s.textures[size_t(m.base_color_texture.texture)];
  EXPECT_EQ(colour.wrap_s, WrapMode::ClampToEdge);
  EXPECT_EQ(colour.wrap_t, WrapMode::MirroredRepeat);
  EXPECT_TRUE(colour.nearest);
  EXPECT_NEAR(fetch_texel(colour, 0, 0)[0], 0.50289f, 1e-4);  // sRGB 188 decoded
  // The same image as metallic-roughness stays linear: a second Texture.
  ASSERT_TRUE(m.metallic_roughness_texture.present());
  EXPECT_NE(m.metallic_roughness_texture.texture, m.base_color_texture.texture);
  EXPECT_NEAR(fetch_texel(s.textures[size_t(m.metallic_roughness_texture.texture)], 0, 0)[0], 188.0f / 255, 1e-6);
  EXPECT_EQ(m.alpha_mode, AlphaMode::Mask);
  EXPECT_FLOAT_EQ(m.alpha_cutoff, 0.3f);
  EXPECT_TRUE(m.double_sided);
  // Clamp in s: u = 5 reads the right edge texel (black); nearest.
  EXPECT_NEAR(lookup_texture(colour, {5, 0.5f})[0], 0, 1e-6);
  EXPECT_NEAR(lookup_texture(colour, {-5, 0.5f})[0], 0.50289f, 1e-4);
}

TEST(Gltf, EmissiveStrengthAndPunctualLights) {
  TempDir dir("lights");
  GltfBuilder b = quad_builder();
  b.materials[0] = R"({"emissiveFactor":[1,0.5,0.25],"extensions":{"KHR_materials_emissive_strength":{"emissiveStrength":4}}})";
  b.extensions_used = {"KHR_materials_emissive_strength", "KHR_lights_punctual"};
  b.lights.push_back(R"({"type":"point","color":[1,0.9,0.8],"intensity":100,"name":"bulb"})");
  b.lights.push_back(R"({"type":"spot","intensity":5,"spot":{"innerConeAngle":0.1,"outerConeAngle":0.4}})");
  b.lights.push_back(R"({"type":"directional","intensity":3})");
  b.add_node(R"("translation":[1,2,3],"extensions":{"KHR_lights_punctual":{"light":0}})");
  b.add_node(R"("translation":[0,4,0],"rotation":[-0.7071067811865476,0,0,0.7071067811865476],"extensions":{"KHR_lights_punctual":{"light":1}})");
  b.add_node(R"("extensions":{"KHR_lights_punctual":{"light":2}})");
  b.write_glb(dir.file("l.glb"));
  const Scene s = load_gltf(dir.file("l.glb"));
  EXPECT_FLOAT_EQ(s.materials[0].emissive.x, 4);
  EXPECT_FLOAT_EQ(s.materials[0].emissive.y, 2);
  EXPECT_FLOAT_EQ(s.materials[0].emissive.z, 1);
  ASSERT_EQ(s.lights.size(), 3u);
  EXPECT_EQ(s.lights[0].type, PunctualLight::Type::Point);
  EXPECT_EQ(s.lights[0].name, "bulb");
  EXPECT_FLOAT_EQ(s.lights[0].intensity, 100);
  EXPECT_EQ(s.lights[0].position, (Vec3f{1, 2, 3}));
  EXPECT_FLOAT_EQ(s.lights[0].color.y, 0.9f);
  // -90 deg about x turns -z into -y: the spot points straight down.
  EXPECT_EQ(s.lights[1].type, PunctualLight::Type::Spot);
  EXPECT_NEAR(s.lights[1].direction.y, -1, 1e-6);
  EXPECT_NEAR(s.lights[1].direction.z, 0, 1e-6);
  EXPECT_FLOAT_EQ(s.lights[1].outer_cone_rad, 0.4f);
  EXPECT_EQ(s.lights[2].type, PunctualLight::Type::Directional);
  EXPECT_NEAR(s.lights[2].direction.z, -1, 1e-6);
}

TEST(Gltf, LoaderLeavesTheNoLightWarningToTheApp) {
  // Only the app knows whether --env lights the scene, so it alone warns (once); the
  // loader stays silent about lights either way.
  TempDir dir("nolight");
  GltfBuilder b = quad_builder();
  b.write_glb(dir.file("dark.glb"));
  const Scene dark = load_gltf(dir.file("dark.glb"));
  EXPECT_FALSE(has_warning(dark, "light"));
  EXPECT_FALSE(has_warning(dark, "emissive"));
  b.lights.push_back(R"({"type":"point"})");
  b.add_node(R"("extensions":{"KHR_lights_punctual":{"light":0}})");
  b.write_glb(dir.file("a.glb"));
  EXPECT_FALSE(has_warning(load_gltf(dir.file("a.glb")), "light"));
}

TEST(Gltf, SparseAccessorReplacesElements) {
  TempDir dir("sparse");
  GltfBuilder b;
  const int base = b.add_view(std::vector<float>{0, 0, 0, 9, 9, 9, 0, 1, 0});
  const int sp_idx = b.add_view(std::vector<uint16_t>{1, 0});  // padded to 4 bytes
  const int sp_val = b.add_view(std::vector<float>{1, 0, 0});
  b.add_accessor(base, k_float, 3, "VEC3",
                 ",\"sparse\":{\"count\":1,\"indices\":{\"bufferView\":" + std::to_string(sp_idx) +
                     ",\"componentType\":5123},\"values\":{\"bufferView\":" + std::to_string(sp_val) + "}}");
  // A second, sparse-only accessor (no bufferView: zeros, then two replaced).
  const int idx2 = b.add_view(std::vector<uint32_t>{1, 2});
  const int val2 = b.add_view(std::vector<float>{2, 0, 0, 0, 2, 0});
  b.add_accessor(-1, k_float, 3, "VEC3",
                 ",\"sparse\":{\"count\":2,\"indices\":{\"bufferView\":" + std::to_string(idx2) +
                     ",\"componentType\":5125},\"values\":{\"bufferView\":" + std::to_string(val2) + "}}");
  b.add_mesh("a", "\"POSITION\":0");
  b.meshes.push_back(R"({"name":"b","primitives":[{"attributes":{"POSITION":1}}]})");
  b.add_node(R"("mesh":0)");
  b.add_node(R"("mesh":1)");
  b.write_gltf(dir.file("s.gltf"), "s.bin");
  const Scene s = load_gltf(dir.file("s.gltf"));
  ASSERT_EQ(s.meshes.size(), 2u);
  EXPECT_EQ(s.meshes[0].positions[1], (Vec3f{1, 0, 0}));
  EXPECT_EQ(s.meshes[1].positions[0], (Vec3f{0, 0, 0}));
  EXPECT_EQ(s.meshes[1].positions[1], (Vec3f{2, 0, 0}));
  EXPECT_EQ(s.meshes[1].positions[2], (Vec3f{0, 2, 0}));
  // Non-indexed: vertices 0, 1, 2 in order.
  EXPECT_EQ(s.meshes[0].indices, (std::vector<uint32_t>{0, 1, 2}));
}

TEST(Gltf, NormalizedIntegersAndAllIndexTypes) {
  TempDir dir("ints");
  GltfBuilder b;
  // Positions as normalized shorts (KHR_mesh_quantization): 32767 -> 1, -32768 -> -1.
  const std::vector<int16_t> pos = {0, 0, 0, 0, 32767, 0, 0, 0, -32768, 32767, 0, 0};  // stride 8: padded
  const int pv = b.add_view(pos.data(), pos.size() * 2, 8);
  const int pa = b.add_accessor(pv, test::k_short, 3, "VEC3", ",\"normalized\":true");
  const std::vector<uint8_t> uv = {0, 255, 255, 128, 51, 0, 0, 0};
  const int ua = b.add_accessor(b.add_view(uv), k_ubyte, 3, "VEC2", ",\"normalized\":true");
  const std::vector<uint16_t> uv16 = {65535, 0, 0, 65535, 32768, 0};
  const int ua16 = b.add_accessor(b.add_view(uv16), k_ushort, 3, "VEC2", ",\"normalized\":true");
  const int i8 = b.add_accessor(b.add_view(std::vector<uint8_t>{0, 1, 2, 0}), k_ubyte, 3, "SCALAR");
  const int i32 = b.add_accessor(b.add_view(std::vector<uint32_t>{2, 1, 0}), k_uint, 3, "SCALAR");
  const std::string attrs = "\"POSITION\":" + std::to_string(pa) + ",\"TEXCOORD_0\":" + std::to_string(ua) +
                            ",\"TEXCOORD_1\":" + std::to_string(ua16);
  b.add_mesh("u8", attrs, i8);
  b.add_mesh("u32", attrs, i32);
  b.add_node(R"("mesh":0)");
  b.add_node(R"("mesh":1)");
  b.extensions_used = b.extensions_required = {"KHR_mesh_quantization"};
  b.write_glb(dir.file("q.glb"));
  const Scene s = load_gltf(dir.file("q.glb"));
  ASSERT_EQ(s.meshes.size(), 2u);
  const Mesh& m = s.meshes[0];
  EXPECT_EQ(m.positions[0], (Vec3f{0, 0, 0}));
  EXPECT_EQ(m.positions[1], (Vec3f{1, 0, 0}));
  EXPECT_EQ(m.positions[2], (Vec3f{-1, 1, 0}));
  EXPECT_FLOAT_EQ(m.texcoords[0][1].y, 128.0f / 255);
  EXPECT_FLOAT_EQ(m.texcoords[0][2].x, 0.2f);  // 51 / 255
  EXPECT_FLOAT_EQ(m.texcoords[1][2].x, 32768.0f / 65535);
  // uint32 indices 2, 1, 0: first-use renumbering maps file vertex 2 to 0.
  const Mesh& r = s.meshes[1];
  EXPECT_EQ(r.positions[0], (Vec3f{-1, 1, 0}));
  EXPECT_EQ(r.positions[2], (Vec3f{0, 0, 0}));
}

TEST(Gltf, StripAndFanAreConvertedLinesWarn) {
  TempDir dir("modes");
  GltfBuilder b;
  const int pos = b.add_floats({0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0}, "VEC3", 3);
  b.add_mesh("strip", "\"POSITION\":" + std::to_string(pos), -1, -1, 5);
  b.add_mesh("fan", "\"POSITION\":" + std::to_string(pos), -1, -1, 6);
  b.add_mesh("wire", "\"POSITION\":" + std::to_string(pos), -1, -1, 1);
  b.add_node(R"("mesh":0)");
  b.add_node(R"("mesh":1)");
  b.add_node(R"("mesh":2)");
  b.write_glb(dir.file("m.glb"));
  const Scene s = load_gltf(dir.file("m.glb"));
  ASSERT_EQ(s.meshes.size(), 2u);
  // Strip (spec): triangles (0, 1, 2), (1, 3, 2).
  EXPECT_EQ(s.meshes[0].indices, (std::vector<uint32_t>{0, 1, 2, 1, 3, 2}));
  // Fan (spec): (1, 2, 0), (2, 3, 0) in file numbering; renumbered in first-use order 1->0, 2->1, 0->2, 3->3.
  EXPECT_EQ(s.meshes[1].indices, (std::vector<uint32_t>{0, 1, 2, 1, 3, 2}));
  EXPECT_EQ(s.meshes[1].positions[0], (Vec3f{1, 0, 0}));
  EXPECT_TRUE(has_warning(s, "mesh 2 'wire' primitive 0: mode LINES is not triangles"));
}

TEST(Gltf, DegenerateTrianglesAreSkippedAndCounted) {
  TempDir dir("degenerate");
  GltfBuilder b;
  const int pos = b.add_floats({0, 0, 0, 1, 0, 0, 0, 1, 0, 2, 0, 0}, "VEC3", 3);
  // (0 1 2) good; (0 0 1) repeated index; (0 1 3) collinear.
  const int ind = b.add_accessor(b.add_view(std::vector<uint32_t>{0, 1, 2, 0, 0, 1, 0, 1, 3}), k_uint, 9, "SCALAR");
  b.add_mesh("d", "\"POSITION\":" + std::to_string(pos), ind);
  b.add_node(R"("mesh":0)");
  b.write_glb(dir.file("d.glb"));
  const Scene s = load_gltf(dir.file("d.glb"));
  EXPECT_EQ(s.stats.degenerate_triangles_skipped, 2u);
  EXPECT_EQ(s.stats.triangles, 1u);
  EXPECT_EQ(s.meshes[0].indices.size(), 3u);
}

TEST(Gltf, RepeatedMeshBecomesInstances) {
  TempDir dir("instances");
  GltfBuilder b = quad_builder();
  b.add_node(R"("mesh":0,"translation":[5,0,0])");
  b.write_glb(dir.file("i.glb"));
  const Scene s = load_gltf(dir.file("i.glb"));
  ASSERT_EQ(s.meshes.size(), 1u);
  ASSERT_EQ(s.instances.size(), 2u);
  EXPECT_EQ(s.stats.triangles, 4u);
  Accel accel(s);
  auto a = accel.intersect({{0.5f, 0.5f, 1}, {0, 0, -1}});
  auto c = accel.intersect({{5.5f, 0.5f, 1}, {0, 0, -1}});
  ASSERT_TRUE(a && c);
  EXPECT_EQ(a->instance, 0u);
  EXPECT_EQ(c->instance, 1u);
}

TEST(Gltf, EmbeddedImageInGlbBufferView) {
  TempDir dir("glbimage");
  ImageRgb img(1, 1);
  img.at(0, 0) = {1, 0, 0};
  write_image_srgb(dir.file("red.png"), img, 1.0f);
  std::ifstream in(dir.file("red.png"), std::ios::binary);
  const std::vector<unsigned char> png((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  GltfBuilder b = quad_builder();
  const int view = b.add_view(png.data(), png.size());
  b.images.push_back("{\"bufferView\":" + std::to_string(view) + ",\"mimeType\":\"image/png\"}");
  b.textures.push_back(R"({"source":0})");
  b.materials[0] = R"({"pbrMetallicRoughness":{"baseColorTexture":{"index":0}}})";
  b.write_glb(dir.file("g.glb"));
  const Scene s = load_gltf(dir.file("g.glb"));
  ASSERT_EQ(s.textures.size(), 1u);
  EXPECT_EQ(s.textures[0].width, 1);
  EXPECT_FLOAT_EQ(fetch_texel(s.textures[0], 0, 0)[0], 1);
  EXPECT_FLOAT_EQ(fetch_texel(s.textures[0], 0, 0)[1], 0);
}

// ---- rejections ----

TEST(GltfRejects, OutOfRangeIndex) {
  TempDir dir("badindex");
  GltfBuilder b;
  const int pos = b.add_floats({0, 0, 0, 1, 0, 0, 0, 1, 0}, "VEC3", 3);
  const int ind = b.add_accessor(b.add_view(std::vector<uint16_t>{0, 1, 7, 0}), k_ushort, 3, "SCALAR");
  b.add_mesh("broken", "\"POSITION\":" + std::to_string(pos), ind);
  b.add_node(R"("mesh":0)");
  b.write_glb(dir.file("b.glb"));
  const std::string e = error_of(dir.file("b.glb"));
  EXPECT_NE(e.find(dir.file("b.glb") + ": mesh 0 'broken' primitive 0 indices (accessor 1): index 2 = 7 is out of range (3 vertices)"),
            std::string::npos) << e;
}

TEST(GltfRejects, NonFinitePosition) {
  TempDir dir("nan");
  GltfBuilder b;
  const int pos = b.add_floats({0, 0, 0, 1, std::nanf(""), 0, 0, 1, 0}, "VEC3", 3);
  b.add_mesh("nanny", "\"POSITION\":" + std::to_string(pos));
  b.add_node(R"("mesh":0)");
  b.write_glb(dir.file("n.glb"));
  EXPECT_NE(error_of(dir.file("n.glb")).find("mesh 0 'nanny' primitive 0 POSITION (accessor 0): vertex 1 is not finite"),
            std::string::npos) << error_of(dir.file("n.glb"));
  GltfBuilder c;
  const int p2 = c.add_floats({0, 0, 0, 1, INFINITY, 0, 0, 1, 0}, "VEC3", 3);
  c.add_mesh("inf", "\"POSITION\":" + std::to_string(p2));
  c.add_node(R"("mesh":0)");
  c.write_glb(dir.file("i.glb"));
  EXPECT_NE(error_of(dir.file("i.glb")).find("'inf'"), std::string::npos);
}

TEST(GltfRejects, NodeCycle) {
  TempDir dir("cycle");
  GltfBuilder b = quad_builder();  // node 0 is the quad; nodes 1 and 2 are each other's child
  b.add_node(R"("name":"b","children":[2])", false);
  b.add_node(R"("name":"c","children":[1])", false);
  b.write_glb(dir.file("c.glb"));
  const std::string e = error_of(dir.file("c.glb"));
  EXPECT_NE(e.find("cycle in the node hierarchy"), std::string::npos) << e;
  EXPECT_TRUE(e.find("node 1 'b'") != std::string::npos || e.find("node 2 'c'") != std::string::npos) << e;

  GltfBuilder self = quad_builder();
  self.nodes[0] = R"({"name":"loop","mesh":0,"children":[0]})";
  self.write_glb(dir.file("s.glb"));
  EXPECT_NE(error_of(dir.file("s.glb")).find("node 0 'loop': is its own child"), std::string::npos);

  GltfBuilder two = quad_builder();
  two.nodes[0] = R"({"name":"a","mesh":0,"children":[1]})";
  two.add_node(R"("name":"shared")", false);
  two.add_node(R"("name":"other","children":[1])", false);
  two.write_glb(dir.file("t.glb"));
  EXPECT_NE(error_of(dir.file("t.glb")).find("node 1 'shared': has two parents"), std::string::npos)
      << error_of(dir.file("t.glb"));
}

TEST(GltfRejects, BufferShorterThanView) {
  TempDir dir("shortbuffer");
  GltfBuilder b = quad_builder();
  // A view claiming 64 bytes beyond the end of the buffer.
  b.buffer_views.push_back("{\"buffer\":0,\"byteOffset\":0,\"byteLength\":" + std::to_string(b.bin.size() + 64) + "}");
  b.write_gltf(dir.file("v.gltf"), "v.bin");
  const std::string e = error_of(dir.file("v.gltf"));
  EXPECT_NE(e.find("bufferView 4: bytes 0 to " + std::to_string(b.bin.size() + 64) + " run past the end of buffer 0"),
            std::string::npos) << e;
}

TEST(GltfRejects, AccessorPastItsView) {
  TempDir dir("accessor");
  GltfBuilder b;
  const int view = b.add_view(std::vector<float>{0, 0, 0, 1, 0, 0, 0, 1, 0});
  b.add_accessor(view, k_float, 4, "VEC3");  // 4 vertices in a 3-vertex view
  b.add_mesh("long", "\"POSITION\":0");
  b.add_node(R"("mesh":0)");
  b.write_glb(dir.file("a.glb"));
  const std::string e = error_of(dir.file("a.glb"));
  EXPECT_NE(e.find("mesh 0 'long' primitive 0 POSITION (accessor 0): 4 elements of 12 bytes"), std::string::npos) << e;
}

TEST(GltfRejects, SparseIndexOutOfRange) {
  TempDir dir("sparsebad");
  GltfBuilder b;
  const int base = b.add_view(std::vector<float>{0, 0, 0, 1, 0, 0, 0, 1, 0});
  const int si = b.add_view(std::vector<uint32_t>{5});
  const int sv = b.add_view(std::vector<float>{1, 1, 1});
  b.add_accessor(base, k_float, 3, "VEC3",
                 ",\"sparse\":{\"count\":1,\"indices\":{\"bufferView\":" + std::to_string(si) +
                     ",\"componentType\":5125},\"values\":{\"bufferView\":" + std::to_string(sv) + "}}");
  b.add_mesh("s", "\"POSITION\":0");
  b.add_node(R"("mesh":0)");
  b.write_glb(dir.file("s.glb"));
  EXPECT_NE(error_of(dir.file("s.glb")).find("sparse index 0 = 5 is out of range (count 3)"), std::string::npos)
      << error_of(dir.file("s.glb"));
}

TEST(GltfRejects, MissingTextureUnlessAllowed) {
  TempDir dir("missing");
  GltfBuilder b = quad_builder();
  b.images.push_back(R"({"uri":"textures/nowhere.png"})");
  b.textures.push_back(R"({"source":0})");
  b.materials[0] = R"({"name":"m","pbrMetallicRoughness":{"baseColorTexture":{"index":0}}})";
  b.write_gltf(dir.file("m.gltf"), "m.bin");
  const std::string e = error_of(dir.file("m.gltf"));
  EXPECT_NE(e.find("texture file not found: " + dir.file("textures/nowhere.png")), std::string::npos) << e;
  EXPECT_EQ(e.find(dir.file("m.gltf") + ": "), 0u) << e;

  LoadOptions allow;
  allow.allow_missing_textures = true;
  const Scene s = load_gltf(dir.file("m.gltf"), allow);
  EXPECT_TRUE(has_warning(s, "texture file not found: " + dir.file("textures/nowhere.png")));
  ASSERT_EQ(s.textures.size(), 1u);
  EXPECT_FLOAT_EQ(fetch_texel(s.textures[0], 0, 0)[0], 0.5f);
}

// Required extensions that lensrender lacks are named in one error; merely used ones give
// one warning; the material extensions it supports are read.
TEST(Gltf, MaterialExtensionsAndUnsupportedOnes) {
  TempDir dir("matext");
  GltfBuilder b = quad_builder();
  b.materials[0] = R"({"name":"glass","pbrMetallicRoughness":{"roughnessFactor":0.2},"extensions":{)"
                   R"("KHR_materials_transmission":{"transmissionFactor":0.9},"KHR_materials_ior":{"ior":1.33},)"
                   R"("KHR_materials_volume":{"thicknessFactor":0.1,"attenuationDistance":0.5,"attenuationColor":[0.5,0.8,1]},)"
                   R"("KHR_materials_specular":{"specularFactor":0.5}}})";
  b.extensions_used = {"KHR_materials_transmission", "KHR_materials_ior", "KHR_materials_volume",
                       "KHR_materials_specular", "KHR_materials_sheen", "KHR_materials_clearcoat"};
  b.write_glb(dir.file("g.glb"));
  const Scene s = load_gltf(dir.file("g.glb"));
  const Material& m = s.materials[0];
  EXPECT_FLOAT_EQ(m.transmission, 0.9f);
  EXPECT_FLOAT_EQ(m.ior, 1.33f);
  EXPECT_FALSE(m.thin_walled);
  EXPECT_FLOAT_EQ(m.attenuation_distance_m, 0.5f);
  EXPECT_FLOAT_EQ(m.attenuation_color.y, 0.8f);
  EXPECT_FLOAT_EQ(m.specular, 0.5f);
  int ignored = 0;
  for (const auto& w : s.warnings) ignored += w.find("uses extensions KHR_materials_sheen, KHR_materials_clearcoat") != std::string::npos;
  EXPECT_EQ(ignored, 1);
  // Transmission without KHR_materials_volume: thin-walled (the spec's default).
  b.materials[0] = R"({"extensions":{"KHR_materials_transmission":{"transmissionFactor":1}}})";
  b.extensions_required = {"KHR_materials_transmission", "KHR_materials_sheen", "KHR_materials_anisotropy"};
  b.write_glb(dir.file("r.glb"));
  EXPECT_NE(error_of(dir.file("r.glb")).find("requires extensions KHR_materials_sheen, KHR_materials_anisotropy, which"),
            std::string::npos);
  b.extensions_required = {"KHR_materials_transmission"};
  b.write_glb(dir.file("t.glb"));
  EXPECT_TRUE(load_gltf(dir.file("t.glb")).materials[0].thin_walled);
  b.materials[0] = R"({"extensions":{"KHR_materials_ior":{"ior":0.5}}})";
  b.write_glb(dir.file("i.glb"));
  EXPECT_NE(error_of(dir.file("i.glb")).find("ior 0.5"), std::string::npos);
}

TEST(GltfRejects, UnsupportedRequiredExtensionAndMissingFile) {
  TempDir dir("ext");
  GltfBuilder b = quad_builder();
  b.extensions_used = b.extensions_required = {"EXT_mesh_gpu_instancing"};
  b.write_glb(dir.file("d.glb"));
  EXPECT_NE(error_of(dir.file("d.glb")).find("requires extension EXT_mesh_gpu_instancing, which"), std::string::npos);
  EXPECT_NE(error_of(dir.file("absent.gltf")).find("absent.gltf: file not found"), std::string::npos);
  std::ofstream(dir.file("junk.gltf")) << "{ not json";
  EXPECT_NE(error_of(dir.file("junk.gltf")).find("junk.gltf: invalid glTF"), std::string::npos);
}

// tinygltf 2.7 throws std::out_of_range for a .glb whose buffer declares 0 bytes (it copies
// the BIN chunk with data.at(0)): an invalid glTF, not a crash.
TEST(GltfRejects, GlbBufferOfZeroBytes) {
  TempDir dir("zero");
  quad_builder().write_glb(dir.file("q.glb"));
  std::string bytes;
  {
    std::ifstream in(dir.file("q.glb"), std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  const std::string key = "\"buffers\":[{\"byteLength\":";
  const size_t at = bytes.find(key) + key.size(), end = bytes.find_first_not_of("0123456789", at);
  ASSERT_GT(end, at);
  bytes.replace(at, end - at, "0" + std::string(end - at - 1, ' '));  // same length: the chunk sizes hold
  std::ofstream(dir.file("zero.glb"), std::ios::binary) << bytes;
  const std::string e = error_of(dir.file("zero.glb"));
  EXPECT_EQ(e.rfind(dir.file("zero.glb") + ": invalid glTF: the parser failed (", 0), 0u) << e;
}

}  // namespace
}  // namespace lr
