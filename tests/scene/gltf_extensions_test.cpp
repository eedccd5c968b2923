// glTF material extensions as exporters use them (issue 23): KHR_materials_specular's colour
// combined with KHR_materials_ior as the spec says, KHR_materials_unlit as an emitter of its
// base colour, the layers lensrender does not model reported once.
#include <gtest/gtest.h>

#include <string>

#include "../render/block_stats.h"
#include "../render/test_scenes.h"
#include "render/materials.h"
#include "render/renderer.h"
#include "scene/accel.h"
#include "scene/load_gltf.h"
#include "gltf_builder.h"
#include "temp_dir.h"

namespace lr {
namespace {

using test::GltfBuilder;
using test::k_ushort;
using test::TempDir;

// A quad with normals (0, 0, 1)-style `normal` and the given corners, material `material`.
void add_quad(GltfBuilder& b, const std::vector<float>& corners, const std::vector<float>& normal, int material) {
  const int pos = b.add_floats(corners, "VEC3", 3);
  std::vector<float> n;
  for (int i = 0; i < 4; ++i) n.insert(n.end(), normal.begin(), normal.end());
  const int nrm = b.add_floats(n, "VEC3", 3);
  const std::vector<uint16_t> idx = {0, 1, 2, 0, 2, 3};
  const int ind = b.add_accessor(b.add_view(idx), k_ushort, 6, "SCALAR");
  const int mesh = b.add_mesh("quad" + std::to_string(b.meshes.size()),
                              "\"POSITION\":" + std::to_string(pos) + ",\"NORMAL\":" + std::to_string(nrm), ind, material);
  b.add_node("\"mesh\":" + std::to_string(mesh));
}

// A 4 x 4 m floor of `material_json` (facing +Y) under a directional light and a sky of 0.5.
Scene floor_scene(const TempDir& dir, const std::string& material_json, const std::string& name) {
  GltfBuilder b;
  b.materials.push_back(material_json);
  add_quad(b, {-2, 0, 2, 2, 0, 2, 2, 0, -2, -2, 0, -2}, {0, 1, 0}, 0);
  b.lights.push_back(R"({"type":"directional","intensity":2})");
  b.add_node(R"("rotation":[-0.3826834,0,0,0.9238795],"extensions":{"KHR_lights_punctual":{"light":0}})");
  b.extensions_used = {"KHR_lights_punctual", "KHR_materials_specular", "KHR_materials_ior"};
  b.write_glb(dir.file(name));
  Scene s = load_gltf(dir.file(name));
  s.environment.constant = {0.5f, 0.5f, 0.5f};
  return s;
}

test::BlockStats render_blocks(const Scene& scene, uint64_t seed_base, Vec3d from, Vec3d at) {
  const Accel accel(scene);
  const Camera camera = test::make_pinhole(from, at, 0.5, 32, 32);
  return test::render_blocks(12, seed_base, 8, [&](uint64_t seed) {
    RenderSettings rs;
    rs.width = rs.height = 32;
    rs.spp = 4;
    rs.max_depth = 3;
    rs.seed = seed;
    rs.quiet = true;
    rs.threads = 2;
    return render_image(accel, camera, rs).image;
  });
}

double max_abs_z(const test::BlockStats& a, const test::BlockStats& b) {
  double z = 0;
  for (size_t i = 0; i < a.mean.size(); ++i) z = std::max(z, std::abs(test::block_z(a, b, i)));
  return z;
}

// Sketchfab-style "specular off": ior 1000 with specularColorFactor 0. By the extension,
// F0 = min(f0(1000) * 0, 1) = 0 and F90 = specularFactor = 1: the Fresnel of a dielectric of
// index 1 (f0(1) = 0) without the extension, so both render the same; ior 1000 alone (what
// lensrender made of the pair before) is a near-white mirror and renders otherwise.
TEST(GltfSpecular, ColourZeroWithIor1000IsTheMaterialWithoutAnF0) {
  TempDir dir("specular");
  const std::string base = R"("pbrMetallicRoughness":{"baseColorFactor":[0.6,0.4,0.2,1],"metallicFactor":0,"roughnessFactor":0.4})";
  const Scene pair = floor_scene(dir, "{" + base + R"(,"extensions":{"KHR_materials_ior":{"ior":1000},)"
                                       R"("KHR_materials_specular":{"specularColorFactor":[0,0,0]}}})", "pair.glb");
  const Scene no_f0 = floor_scene(dir, "{" + base + R"(,"extensions":{"KHR_materials_ior":{"ior":1}}})", "ior1.glb");
  const Scene mirror = floor_scene(dir, "{" + base + R"(,"extensions":{"KHR_materials_ior":{"ior":1000}}})", "mirror.glb");
  for (const Scene* s : {&pair, &no_f0, &mirror})
    for (const std::string& w : s->warnings) EXPECT_EQ(w.find("specular"), std::string::npos) << w;

  const Vec3d from{0, 1.5, 2.5}, at{0, 0, 0};
  const test::BlockStats a = render_blocks(pair, 1, from, at), b = render_blocks(no_f0, 101, from, at),
                         c = render_blocks(mirror, 201, from, at);
  EXPECT_LT(max_abs_z(a, b), 4.5);
  EXPECT_GT(max_abs_z(a, c), 10.0);  // the test sees the difference the extension makes

  // Smooth, at normal incidence: F = F0 = 0, so the albedo is the base colour's alone.
  Scene smooth = pair;
  smooth.materials[0].roughness = 0;
  const MaterialTable table(smooth);
  SurfaceInteraction si;
  si.material = 0;
  si.front_face = true;
  const BsdfAtWo p = prepare_bsdf(table.bsdf_at(si), {0, 0, 1});
  constexpr int kN = 64;  // stratified over the lobe choice and the direction
  Rgb albedo{0, 0, 0};
  for (int i = 0; i < kN; ++i)
    for (int j = 0; j < kN; ++j)
      for (int k = 0; k < kN; ++k)
        if (const auto s = sample_bsdf(p, (i + 0.5f) / kN, {(j + 0.5f) / kN, (k + 0.5f) / kN}))
          albedo += s->weight * (1.0f / (kN * kN * kN));
  EXPECT_NEAR(albedo.x, 0.6f, 3e-3f);
  EXPECT_NEAR(albedo.y, 0.4f, 3e-3f);
  EXPECT_NEAR(albedo.z, 0.2f, 3e-3f);
}

TEST(GltfSpecular, ColourAndTexturesAreRead) {
  TempDir dir("specular_read");
  const Scene s = floor_scene(dir, R"({"extensions":{"KHR_materials_specular":{"specularFactor":0.5,)"
                                   R"("specularColorFactor":[1,0.5,0.25]}}})", "s.glb");
  EXPECT_FLOAT_EQ(s.materials[0].specular, 0.5f);
  EXPECT_EQ(s.materials[0].specular_color, (Rgb{1, 0.5f, 0.25f}));
  const MaterialTable table(s);
  SurfaceInteraction si;
  si.material = 0;
  const Bsdf bsdf = table.bsdf_at(si);
  EXPECT_FLOAT_EQ(bsdf.f0_rgb.y, 0.02f);  // 0.04 * 0.5
  EXPECT_FLOAT_EQ(bsdf.f0, 0.04f);        // the largest channel scales the diffuse base
}

// A unit unlit quad: seen directly, its base colour exactly; as a lamp over a floor, the
// same image as an emissive quad of that radiance (black, non-scattering otherwise).
TEST(GltfUnlit, BaseColourIsSeenAsIsAndLightsLikeAnEmitter) {
  TempDir dir("unlit");
  const std::string unlit =
      R"({"pbrMetallicRoughness":{"baseColorFactor":[0.3,0.6,0.9,1]},"extensions":{"KHR_materials_unlit":{}}})";
  const std::string emitter = R"({"pbrMetallicRoughness":{"baseColorFactor":[0,0,0,1]},"emissiveFactor":[0.3,0.6,0.9],)"
                              R"("extensions":{"KHR_materials_specular":{"specularFactor":0}}})";
  auto scene = [&](const std::string& lamp, const std::string& name) {
    GltfBuilder b;
    b.materials = {lamp, R"({"pbrMetallicRoughness":{"baseColorFactor":[0.8,0.8,0.8,1],"metallicFactor":0},"doubleSided":true})"};
    add_quad(b, {-0.5f, 1, 0.5f, -0.5f, 1, -0.5f, 0.5f, 1, -0.5f, 0.5f, 1, 0.5f}, {0, -1, 0}, 0);  // facing down
    add_quad(b, {-2, 0, 2, 2, 0, 2, 2, 0, -2, -2, 0, -2}, {0, 1, 0}, 1);
    b.extensions_used = {"KHR_materials_unlit", "KHR_materials_specular"};
    b.write_glb(dir.file(name));
    return load_gltf(dir.file(name));
  };
  const Scene a = scene(unlit, "unlit.glb"), b = scene(emitter, "emitter.glb");
  EXPECT_TRUE(a.warnings.empty()) << a.warnings.front();
  {
    const Accel accel(a);
    const Camera camera = test::make_pinhole({0, 0.2, 0}, {0, 1, 0.2}, 0.2, 8, 8);  // from below
    RenderSettings rs;
    rs.width = rs.height = 8;
    rs.spp = 4;
    rs.max_depth = 4;
    rs.quiet = true;
    for (const Rgb& p : render_image(accel, camera, rs).image.pixels) {
      EXPECT_NEAR(p.x, 0.3f, 1e-5f);
      EXPECT_NEAR(p.y, 0.6f, 1e-5f);
      EXPECT_NEAR(p.z, 0.9f, 1e-5f);
    }
  }
  const Vec3d from{0, 0.6, 2.5}, at{0, 0, 0};
  const test::BlockStats sa = render_blocks(a, 1, from, at), sb = render_blocks(b, 101, from, at);
  double lit = 0;
  for (size_t i = 0; i < sa.mean.size(); ++i) lit = std::max(lit, sa.mean[i]);
  EXPECT_GT(lit, 0.02);  // the floor is lit
  EXPECT_LT(max_abs_z(sa, sb), 4.5);
}

// Layers without a model: one warning naming the extension, whether the file lists it or not.
TEST(GltfExtensions, ClearcoatAndSheenGetOneWarningEach) {
  TempDir dir("layers");
  GltfBuilder b;
  b.materials = {R"({"extensions":{"KHR_materials_clearcoat":{"clearcoatFactor":1}}})",
                 R"({"extensions":{"KHR_materials_clearcoat":{"clearcoatFactor":1},"KHR_materials_sheen":{}}})"};
  add_quad(b, {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0}, {0, 0, 1}, 0);
  add_quad(b, {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0}, {0, 0, 1}, 1);
  for (const bool listed : {false, true}) {
    b.extensions_used = listed ? std::vector<std::string>{"KHR_materials_clearcoat", "KHR_materials_sheen"}
                               : std::vector<std::string>{};
    b.write_glb(dir.file("l.glb"));
    const Scene s = load_gltf(dir.file("l.glb"));
    int clearcoat = 0, sheen = 0;
    for (const std::string& w : s.warnings) {
      clearcoat += w.find("KHR_materials_clearcoat") != std::string::npos;
      sheen += w.find("KHR_materials_sheen") != std::string::npos;
    }
    EXPECT_EQ(clearcoat, 1) << listed;
    EXPECT_EQ(sheen, 1) << listed;
  }
}

}  // namespace
}  // namespace lr
