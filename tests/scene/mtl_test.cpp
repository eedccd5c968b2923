// MTL as exporters write it (issue 23): opacity from d, never from the illum number; Maya's
// illum 4 with Tf 1 1 1, Ni 1.00 and Kd 0 0 0 beside map_Kd is an opaque textured surface;
// every texture key is loaded or reported. The rules are docs/scenes.md's table.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "../render/block_stats.h"
#include "../render/test_scenes.h"
#include "core/error.h"
#include "io/image_io.h"
#include "render/renderer.h"
#include "scene/accel.h"
#include "scene/load_obj.h"
#include "temp_dir.h"

namespace lr {
namespace {

using test::TempDir;

// A 2 x 2 m floor (textured, uv over the whole floor) under a 1 m^2 lamp 1 m above it,
// emitting down; the floor's material is `floor` of scene.mtl.
const char* k_room_obj = R"(mtllib scene.mtl
v -1 0 1
v 1 0 1
v 1 0 -1
v -1 0 -1
v -0.5 1 -0.5
v 0.5 1 -0.5
v 0.5 1 0.5
v -0.5 1 0.5
vt 0 0
vt 1 0
vt 1 1
vt 0 1
usemtl floor
f 1/1 2/2 3/3 4/4
usemtl lamp
f 5 6 7 8
)";

void write_room(const TempDir& dir, const std::string& floor_material) {
  std::ofstream(dir.file("scene.obj")) << k_room_obj;
  std::ofstream(dir.file("scene.mtl")) << "newmtl floor\n" << floor_material << "newmtl lamp\nKd 0 0 0\nKe 4 4 4\n";
  // A 4 x 4 checker of dark and light texels: the pattern must show in the render.
  ImageRgb img(4, 4);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 4; ++x) img.at(x, y) = (x + y) % 2 ? Rgb{0.9f, 0.7f, 0.5f} : Rgb{0.1f, 0.1f, 0.1f};
  write_image_srgb(dir.file("checker.png"), img, 1.0f);
}

RenderSettings settings(uint64_t seed) {
  RenderSettings rs;
  rs.width = rs.height = 32;
  rs.spp = 4;
  rs.max_depth = 3;
  rs.seed = seed;
  rs.quiet = true;
  rs.threads = 2;
  return rs;
}

// Per-block statistics of `seeds` renders of the scene from above.
test::BlockStats render_room(const Scene& scene, uint64_t seed_base) {
  const Accel accel(scene);
  const Camera camera = test::make_pinhole({0, 2.5, 0.01}, {0, 0, 0}, 0.45, 32, 32);
  return test::render_blocks(16, seed_base, 8, [&](uint64_t seed) { return render_image(accel, camera, settings(seed)).image; });
}

TEST(Mtl, MayaIllum4WithTextureIsOpaqueTexturedAndMatchesAPlainIllum2Material) {
  TempDir dir("maya");
  write_room(dir, "illum 4\nKd 0.00 0.00 0.00\nKa 0.00 0.00 0.00\nTf 1.00 1.00 1.00\nmap_Kd checker.png\nNi 1.00\n");
  const Scene maya = load_obj(dir.file("scene.obj"));
  const Material& m = maya.materials[0];
  EXPECT_FALSE(m.is_glass());
  EXPECT_EQ(m.alpha_mode, AlphaMode::Opaque);
  ASSERT_TRUE(m.base_color_texture.present());
  EXPECT_EQ(m.base_color, (Rgb{1, 1, 1}));  // the texture replaces Kd 0 0 0
  EXPECT_EQ(m.specular, 0.0f);              // no Ks: no reflective layer, Lambertian
  write_room(dir, "illum 2\nKd 0.8 0.8 0.8\nmap_Kd checker.png\n");
  const Scene plain = load_obj(dir.file("scene.obj"));

  const test::BlockStats a = render_room(maya, 1), b = render_room(plain, 1001);
  double lo = 1e30, hi = 0;
  for (size_t i = 0; i < a.mean.size(); ++i) {
    EXPECT_LT(std::abs(test::block_z(a, b, i)), 4.5) << "block " << i << ": " << a.mean[i] << " vs " << b.mean[i];
    lo = std::min(lo, a.mean[i]);
    hi = std::max(hi, a.mean[i]);
  }
  // Lit and textured: not the black (Kd 0) or see-through (glass) floor of before.
  EXPECT_GT(hi, 0.05);
  EXPECT_GT(hi, 2 * lo);
}

// d 0.5 on a black Lambertian quad in front of a unit environment: half of the quad's area
// lets the environment through (stochastic coverage), the other half is black, so the
// image's mean is 0.5.
TEST(Mtl, DissolveOnAnOpaqueMaterialBlends) {
  TempDir dir("blend");
  std::ofstream(dir.file("scene.obj")) << "mtllib scene.mtl\nv -5 -5 0\nv 5 -5 0\nv 5 5 0\nv -5 5 0\n"
                                          "usemtl half\nf 1 2 3 4\n";
  std::ofstream(dir.file("scene.mtl")) << "newmtl half\nKd 0 0 0\nd 0.5\nillum 2\n";
  Scene s = load_obj(dir.file("scene.obj"));
  ASSERT_EQ(s.materials[0].alpha_mode, AlphaMode::Blend);
  s.environment.constant = {1, 1, 1};
  const Accel accel(s);
  const Camera camera = test::make_pinhole({0, 0, 3}, {0, 0, 0}, 0.5, 32, 32);
  RenderSettings rs = settings(3);
  rs.spp = 16;
  const ImageRgb img = render_image(accel, camera, rs).image;
  double sum = 0;
  for (const Rgb& p : img.pixels) sum += (p.x + p.y + p.z) / 3;
  EXPECT_NEAR(sum / double(img.pixels.size()), 0.5, 0.02);
}

TEST(Mtl, GlassNeedsDissolveOrATransmissionFilterWithARealIndex) {
  TempDir dir("glass");
  std::ofstream(dir.file("scene.obj")) << "mtllib scene.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\n"
                                          "usemtl a\nf 1 2 3\nusemtl b\nf 1 2 3\nusemtl c\nf 1 2 3\nusemtl d\nf 1 2 3\n";
  std::ofstream(dir.file("scene.mtl")) << "newmtl a\nillum 7\nKd 0.2 0.2 0.2\nd 0.3\nNi 1.45\n"  // glass, 70%
                                          "newmtl b\nillum 6\nKs 0.5 0.5 0.5\nNi 1.00\n"           // reflective layer
                                          "newmtl c\nillum 4\nNi 0.5\nTf 0.9 0.9 0.9\n"           // Ni <= 1: opaque
                                          "newmtl d\nillum 4\nNi 1.33\nTf 0.9 1 1\n";             // water
  const Scene s = load_obj(dir.file("scene.obj"));
  ASSERT_EQ(s.materials.size(), 4u);
  EXPECT_FLOAT_EQ(s.materials[0].transmission, 0.7f);
  EXPECT_FALSE(s.materials[0].thin_walled);
  EXPECT_FLOAT_EQ(s.materials[0].ior, 1.45f);
  const Material& layer = s.materials[1];
  EXPECT_FALSE(layer.is_glass());
  EXPECT_EQ(layer.specular, 1.0f);
  EXPECT_EQ(layer.specular_color, (Rgb{0.5f, 0.5f, 0.5f}));
  EXPECT_EQ(layer.roughness, 0.0f);  // the ray-traced reflection is perfect
  EXPECT_EQ(layer.ior, 1.5f);        // Ni 1.00 is no index: the layer's F0 stays 0.04
  EXPECT_FALSE(s.materials[2].is_glass());
  EXPECT_EQ(s.materials[2].ior, 1.5f);
  EXPECT_TRUE(s.materials[3].is_glass());
  EXPECT_FLOAT_EQ(s.materials[3].ior, 1.33f);
}

TEST(Mtl, EveryTextureKeyIsLoadedOrReported) {
  TempDir dir("keys");
  std::ofstream(dir.file("scene.obj")) << "mtllib scene.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\n"
                                          "usemtl all\nf 1/1 2/2 3/3\nusemtl mirror\nf 1/1 2/2 3/3\n"
                                          "usemtl bumpy\nf 1/1 2/2 3/3\n";
  ImageRgb img(2, 2);
  img.at(0, 0) = {0.5f, 0.5f, 0.5f};
  for (const char* name : {"kd.png", "ks.png", "d.png", "pr.png", "pm.png", "ke.png", "bump.png"})
    write_image_srgb(dir.file(name), img, 1.0f);
  std::ofstream(dir.file("scene.mtl"))
      << "newmtl all\nillum 2\nKd 0.1 0.2 0.3\nKs 0.5 0.5 0.5\nmap_Kd kd.png\nmap_Ks ks.png\nmap_d d.png\n"
         "map_Pr pr.png\nmap_Pm pm.png\nmap_Ke ke.png\nnorm bump.png\n"
         "newmtl mirror\nillum 3\nKs 0.9 0.9 0.9\nmap_Ks ks.png\n"
         "newmtl bumpy\nillum 4\nKd 0 0 0\nmap_Bump bump.png\nbump bump.png\n";
  const Scene s = load_obj(dir.file("scene.obj"));
  const Material& all = s.materials[0];
  EXPECT_TRUE(all.base_color_texture.present());
  EXPECT_TRUE(all.specular_color_texture.present());
  EXPECT_TRUE(all.alpha_texture.present());
  EXPECT_EQ(all.alpha_mode, AlphaMode::Blend);
  EXPECT_TRUE(all.roughness_texture.present());
  EXPECT_TRUE(all.metallic_texture.present());
  EXPECT_TRUE(all.emissive_texture.present());
  EXPECT_EQ(all.emissive, (Rgb{1, 1, 1}));  // map_Ke replaces Ke (absent: 0)
  EXPECT_TRUE(s.materials[1].base_color_texture.present());  // a mirror's colour is Ks
  // Bump and normal maps: reported, one warning per key naming the materials.
  int bump = 0, norm = 0;
  for (const std::string& w : s.warnings) {
    bump += w.find("map_Bump/bump (bump map) is not modelled; ignored on 1 material ('bumpy')") != std::string::npos;
    norm += w.find("norm (normal map) is not modelled; ignored on 1 material ('all')") != std::string::npos;
  }
  EXPECT_EQ(bump, 1);
  EXPECT_EQ(norm, 1);

  // A texture of an illum 4 material is loaded too: missing, it is an error naming it.
  std::ofstream(dir.file("scene.mtl")) << "newmtl all\nillum 4\nTf 1 1 1\nNi 1.00\nmap_Kd absent.png\n";
  try {
    (void)load_obj(dir.file("scene.obj"));
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("map_Kd: texture file not found"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("absent.png"), std::string::npos) << e.what();
  }
}

// tinyobjloader's per-face and per-usemtl warnings: whole lines, each once with a count.
TEST(Mtl, RepeatedWarningsArePrintedOnceWithACount) {
  const Scene s = load_obj_from_memory("v 0 0 0\nv 1 0 0\nv 1 1 0\nusemtl nowhere\nf 1 2 3\nusemtl nowhere\nf 1 2 3\n"
                                       "usemtl nowhere\nf 1 2 3\n",
                                       "", "mem.obj");
  int lines = 0;
  for (const std::string& w : s.warnings) {
    if (w.find("nowhere") == std::string::npos) continue;
    ++lines;
    EXPECT_NE(w.find("(3 times)"), std::string::npos) << w;
  }
  EXPECT_EQ(lines, 1);
  for (const std::string& w : s.warnings) EXPECT_NE(w.back(), '\n') << w;
}

}  // namespace
}  // namespace lr
