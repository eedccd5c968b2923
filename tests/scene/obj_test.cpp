// OBJ + MTL loading, load_scene dispatch and environment maps.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <utility>

#include "core/error.h"
#include "io/image_io.h"
#include "render/materials.h"
#include "scene/accel.h"
#include "scene/load_obj.h"
#include "scene/load_scene.h"
#include "scene/texture.h"
#include "temp_dir.h"

namespace lr {
namespace {

using test::TempDir;

const char* k_obj = R"(# test scene
mtllib scene.mtl
v 0 0 0
v 2 0 0
v 2 0 -2
v 0 0 -2
v 0 3 0
v 1 3 0
v 1.5 3.5 0
v 1 4 0
v 0 4 0
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 1 0
g floor
usemtl checker
f 1/1/1 2/2/1 3/3/1 4/4/1
g lamp
usemtl glow
f 5 6 7 8 9
f 5 5 6
)";

const char* k_mtl = R"(newmtl checker
Kd 1 1 1
Ks 0.5 0.5 0.5
Ns 98
map_Kd textures\checker.png
newmtl glow
Kd 0 0 0
Ke 5 4 3
)";

void write_scene(const TempDir& dir, const std::string& mtl = k_mtl) {
  std::ofstream(dir.file("scene.obj")) << k_obj;
  std::ofstream(dir.file("scene.mtl")) << mtl;
  std::filesystem::create_directories(dir.file("textures"));
  ImageRgb img(2, 2);
  img.at(0, 0) = img.at(1, 1) = {0.5f, 0.5f, 0.5f};  // sRGB code 188
  write_image_srgb(dir.file("textures/checker.png"), img, 1.0f);
}

const Mesh* find_mesh(const Scene& s, const std::string& name) {
  for (const Mesh& m : s.meshes)
    if (m.name == name) return &m;
  return nullptr;
}

TEST(Obj, LoadsGroupsMaterialsTexturesAndTriangulates) {
  TempDir dir("obj");
  write_scene(dir);
  const Scene s = load_obj(dir.file("scene.obj"));
  ASSERT_EQ(s.meshes.size(), 2u);
  const Mesh* floor = find_mesh(s, "floor/checker");
  const Mesh* lamp = find_mesh(s, "lamp/glow");
  ASSERT_TRUE(floor && lamp);
  EXPECT_EQ(floor->indices.size(), 6u);  // quad -> 2 triangles
  EXPECT_EQ(lamp->indices.size(), 9u);   // pentagon -> 3 triangles
  EXPECT_EQ(s.stats.triangles, 5u);
  EXPECT_EQ(s.stats.degenerate_triangles_skipped, 1u);  // f 5 5 6
  EXPECT_FALSE(floor->normals.empty());
  EXPECT_TRUE(lamp->normals.empty());
  // OBJ v is up from the bottom; flipped to glTF's top-down v: vt 0 0 -> (0, 1).
  ASSERT_EQ(floor->texcoords[0].size(), 4u);
  EXPECT_FLOAT_EQ(floor->texcoords[0][0].y, 1);
  EXPECT_FLOAT_EQ(floor->texcoords[0][2].y, 0);

  const Material& checker = s.materials[size_t(floor->material)];
  EXPECT_FLOAT_EQ(checker.metallic, 0);
  // Ns 98: alpha = sqrt(2 / 100) = 0.141421, roughness = sqrt(alpha) = 0.376060.
  EXPECT_NEAR(checker.roughness, 0.376060f, 1e-5);
  ASSERT_TRUE(checker.base_color_texture.present());
  const Texture& t = s.textures[size_t(checker.base_color_texture.texture)];
  EXPECT_EQ(t.path, dir.file("textures/checker.png"));  // Windows backslash resolved
  EXPECT_NEAR(fetch_texel(t, 0, 0)[0], 0.50289f, 1e-4);              // sRGB decoded
  const Material& glow = s.materials[size_t(lamp->material)];
  EXPECT_FLOAT_EQ(glow.emissive.x, 5);
  EXPECT_FLOAT_EQ(glow.roughness, 1);  // no Ks: Lambertian
  EXPECT_FLOAT_EQ(glow.specular, 0);
  EXPECT_FLOAT_EQ(checker.specular, 1);  // Ks/Ns: glossy (the dielectric specular layer)
  EXPECT_FALSE(std::any_of(s.warnings.begin(), s.warnings.end(),
                           [](const std::string& w) { return w.find("no emissive") != std::string::npos; }));
}

TEST(Obj, KdOnlyMaterialIsPureLambertianAndKsMaterialIsGlossy) {
  TempDir dir("lambert");
  write_scene(dir, "newmtl checker\nKd 0.6 0.5 0.4\nnewmtl glow\nKd 0.2 0.2 0.2\nKs 1 1 1\nNs 200\nKe 1 1 1\n");
  const Scene s = load_obj(dir.file("scene.obj"));
  const Material& matte = s.materials[size_t(find_mesh(s, "floor/checker")->material)];
  const Material& shiny = s.materials[size_t(find_mesh(s, "lamp/glow")->material)];
  // Lambertian: f = Kd / pi for every pair of directions, grazing included, where a
  // dielectric specular layer would add its Fresnel peak and darken the base.
  const Bsdf lambert = make_bsdf(matte.base_color, matte.metallic, matte.roughness, matte.specular);
  const Vec3f normal{0, 0, 1}, grazing = normalize(Vec3f{1, 0, 0.05f}), mirror = normalize(Vec3f{-1, 0, 0.05f});
  for (const auto& [wo, wi] : {std::pair{normal, normal}, std::pair{grazing, mirror}, std::pair{grazing, normal}}) {
    const BsdfEval e = eval_bsdf(lambert, wo, wi);
    EXPECT_NEAR(e.f.x, 0.6f / std::numbers::pi_v<float>, 1e-6);
    EXPECT_NEAR(e.f.z, 0.4f / std::numbers::pi_v<float>, 1e-6);
  }
  // Ks/Ns keeps the specular layer: at grazing mirror directions f exceeds the base's Kd / pi.
  const Bsdf glossy = make_bsdf(shiny.base_color, shiny.metallic, shiny.roughness, shiny.specular);
  EXPECT_GT(eval_bsdf(glossy, grazing, mirror).f.x, 10 * 0.2f / std::numbers::pi_v<float>);
}

TEST(Obj, SceneScaleConvertsUnitsToMetres) {
  TempDir dir("scale");
  write_scene(dir);
  ObjLoadOptions options;
  options.scene_scale_m = 0.01;  // centimetres
  const Scene s = load_obj(dir.file("scene.obj"), options);
  Accel accel(s);
  // The floor (y = 0, x in [0, 2] cm) hit from 1 m above at x = 1.5 cm.
  const auto hit = accel.intersect({{0.015f, 1, -0.01f}, {0, -1, 0}});
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->t, 1, 1e-6);
  EXPECT_FALSE(accel.intersect({{1.5f, 1, -1}, {0, -1, 0}}));  // where it would be unscaled
}

TEST(Obj, MissingTextureIsAnErrorUnlessAllowed) {
  TempDir dir("objmissing");
  write_scene(dir, "newmtl m\nKd 1 1 1\nmap_Kd maps\\gone.png\n");
  try {
    load_obj(dir.file("scene.obj"));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("texture file not found: " + dir.file("maps/gone.png")), std::string::npos)
        << e.what();
  }
  ObjLoadOptions allow;
  allow.allow_missing_textures = true;
  const Scene s = load_obj(dir.file("scene.obj"), allow);
  EXPECT_FALSE(s.warnings.empty());
  ASSERT_EQ(s.textures.size(), 1u);
  EXPECT_FLOAT_EQ(fetch_texel(s.textures[0], 0, 0)[0], 0.5f);
}

TEST(Obj, RejectsOutOfRangeAndNonFiniteVertices) {
  TempDir dir("objbad");
  std::ofstream(dir.file("a.obj")) << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n";
  try {
    load_obj(dir.file("a.obj"));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(dir.file("a.obj") + ":"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("out of range"), std::string::npos) << e.what();
  }
  // tinyobjloader reads "nan" as 0, but an overflowing exponent gives inf.
  std::ofstream(dir.file("b.obj")) << "v 0 0 0\nv 1 1e999 0\nv 0 1 0\nf 1 2 3\n";
  try {
    load_obj(dir.file("b.obj"));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not finite"), std::string::npos) << e.what();
  }
  EXPECT_THROW(load_obj(dir.file("none.obj")), InputError);
}

TEST(LoadScene, DispatchesOnExtension) {
  TempDir dir("dispatch");
  write_scene(dir);
  std::filesystem::copy_file(dir.file("scene.obj"), dir.file("SCENE.OBJ"));
  EXPECT_EQ(load_scene(dir.file("SCENE.OBJ")).meshes.size(), 2u);
  std::ofstream(dir.file("x.ply")) << "ply\n";
  try {
    load_scene(dir.file("x.ply"));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).find(dir.file("x.ply") + ": unknown scene format '.ply'"), 0u) << e.what();
  }
}

TEST(Environment, AddsLatLongTexture) {
  TempDir dir("env");
  ImageRgb img(8, 4);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 8; ++x) img.at(x, y) = {2.5f, float(y), float(x)};
  write_image_linear(dir.file("sky.exr"), img);
  Scene s;
  const int t = add_environment_texture(s, dir.file("sky.exr"));
  EXPECT_EQ(s.environment.texture, t);
  ASSERT_EQ(s.textures.size(), 1u);
  EXPECT_EQ(s.textures[0].width, 8);
  EXPECT_FLOAT_EQ(fetch_texel(s.textures[0], 0, 0)[0], 2.5f);  // linear HDR stays as is
  EXPECT_EQ(s.textures[0].wrap_t, WrapMode::ClampToEdge);
  EXPECT_TRUE(s.environment.present());
  try {
    add_environment_texture(s, dir.file("nope.hdr"));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(dir.file("nope.hdr")), std::string::npos);
  }
}

// MTL illumination models 3-7 are the perfect ray-traced terms: illum 3/5 a mirror of
// reflectance Ks, illum 4/6/7 clear glass of index Ni tinted by Tf; Ke emits from the
// front face unless two_sided_emitters.
TEST(Obj, IllumModelsGiveMirrorsAndGlassAndEmittersAreOneSided) {
  TempDir dir("illum");
  std::ofstream(dir.file("scene.obj")) << "mtllib scene.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\n"
                                          "usemtl mirror\nf 1 2 3\nusemtl water\nf 1 2 3\nusemtl glass\nf 1 2 3\n"
                                          "usemtl lamp\nf 1 2 3\n";
  std::ofstream(dir.file("scene.mtl")) << "newmtl mirror\nKd 0 0 0\nKs 0.9 0.8 0.7\nNs 10\nillum 3\n"
                                          "newmtl water\nKd 0.2 0.2 0.2\nNi 1.33\nTf 0.9 1 1\nillum 7\n"
                                          "newmtl glass\nNi 1.5\nTf 1 1 1\nillum 4\n"
                                          "newmtl lamp\nKd 0 0 0\nKe 5 5 5\n";
  for (const bool two_sided : {false, true}) {
    ObjLoadOptions options;
    options.two_sided_emitters = two_sided;
    const Scene s = load_obj(dir.file("scene.obj"), options);
    ASSERT_EQ(s.materials.size(), 4u);
    const Material& mirror = s.materials[0];
    EXPECT_EQ(mirror.metallic, 1.0f);
    EXPECT_EQ(mirror.roughness, 0.0f);  // not Ns 10's roughness 0.64
    EXPECT_FLOAT_EQ(mirror.base_color.y, 0.8f);
    const Material& water = s.materials[1];
    EXPECT_EQ(water.transmission, 1.0f);
    EXPECT_FALSE(water.thin_walled);
    EXPECT_FLOAT_EQ(water.ior, 1.33f);
    ASSERT_TRUE(water.transmission_tint.has_value());
    EXPECT_FLOAT_EQ(water.transmission_tint->x, 0.9f);
    EXPECT_FLOAT_EQ(water.base_color.x, 0.2f);  // Kd: the opaque share's (none here)
    EXPECT_EQ(water.roughness, 0.0f);
    const Material& glass = s.materials[2];
    EXPECT_FLOAT_EQ(glass.ior, 1.5f);
    EXPECT_EQ(glass.transmission_tint, (Rgb{1, 1, 1}));
    EXPECT_TRUE(s.materials[3].double_sided);  // visible from behind (black there)
    EXPECT_EQ(s.materials[3].emits_both_sides, two_sided);
    EXPECT_TRUE(s.materials[0].double_sided);
  }
}

// Dissolve on glass: d (or Tr = 1 - d) is the opacity, so the glass covers 1 - d of the
// surface and the opaque Kd dielectric the rest; d 1 (the default) is all glass. At normal
// incidence a smooth glass of index n then transmits (1 - d)(1 - F0) Tf of the energy, with
// F0 = ((n - 1) / (n + 1))^2 (Fresnel at normal incidence).
TEST(Obj, DissolveIsTheOpaqueShareOfGlassAndTfItsTint) {
  TempDir dir("dissolve");
  std::ofstream(dir.file("scene.obj")) << "mtllib scene.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\n"
                                          "usemtl tinted\nf 1 2 3\nusemtl tr\nf 1 2 3\nusemtl both\nf 1 2 3\n"
                                          "usemtl whole\nf 1 2 3\nusemtl shade\nf 1 2 3\n";
  std::ofstream(dir.file("scene.mtl")) << "newmtl tinted\nKd 0.5 0.4 0.3\nTf 0.9 0.8 0.7\nNi 1.5\nd 0.25\nillum 7\n"
                                          "newmtl tr\nKd 0 0 0\nTr 0.6\nillum 6\n"
                                          "newmtl both\nd 0.9\nTr 0.9\nillum 4\n"
                                          "newmtl whole\nd 1\nNi 1.52\nTf 1 1 1\nillum 7\n"
                                          "newmtl shade\nKd 0.8 0.8 0.8\nd 0.5\n";
  const Scene s = load_obj(dir.file("scene.obj"));
  ASSERT_EQ(s.materials.size(), 5u);
  const Material& tinted = s.materials[0];
  EXPECT_FLOAT_EQ(tinted.transmission, 0.75f);
  EXPECT_EQ(tinted.base_color, (Rgb{0.5f, 0.4f, 0.3f}));
  EXPECT_EQ(tinted.transmission_tint, (Rgb{0.9f, 0.8f, 0.7f}));
  EXPECT_FLOAT_EQ(s.materials[1].transmission, 0.6f);  // Tr 0.6 = d 0.4
  EXPECT_EQ(s.materials[1].transmission_tint, (Rgb{1, 1, 1}));  // no Tf: clear
  EXPECT_NEAR(s.materials[2].transmission, 0.1f, 1e-6f);  // d wins over Tr
  EXPECT_EQ(s.materials[3].transmission, 1.0f);  // d 1, but Tf with a real index: glass
  // Not glass: d is coverage, blended.
  EXPECT_EQ(s.materials[4].transmission, 0.0f);
  EXPECT_EQ(s.materials[4].alpha_mode, AlphaMode::Blend);
  EXPECT_FLOAT_EQ(s.materials[4].base_alpha, 0.5f);

  // The energy the BSDF sends through at normal incidence, by stratified lobe choices (the
  // smooth lobes are deltas: u picks nothing).
  const MaterialTable table(s);
  SurfaceInteraction si;
  si.material = 0;
  si.front_face = true;
  const BsdfAtWo b = prepare_bsdf(table.bsdf_at(si), {0, 0, 1});
  constexpr int kN = 4096;
  Rgb transmitted{0, 0, 0};
  for (int i = 0; i < kN; ++i)
    if (const auto bs = sample_bsdf(b, (i + 0.5f) / kN, {0.5f, 0.5f}); bs && bs->transmitted)
      transmitted += bs->weight * (bs->eta_scale / kN);  // energy form: radiance times eta^2
  const float f0 = 0.04f;  // ((1.5 - 1) / (1.5 + 1))^2
  for (int c = 0; c < 3; ++c)
    EXPECT_NEAR(transmitted[c], 0.75f * (1 - f0) * tinted.transmission_tint.value()[c], 2e-3f) << c;
}

}  // namespace
}  // namespace lr
