// Scenes as files bring them, rendered: one-sided OBJ emitters (dark behind, no halo on the
// ceiling of a Cornell box whose light hangs 1 cm below it), vertex colours, doubleSided.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include "render/renderer.h"
#include "scene/accel.h"
#include "scene/load_scene.h"
#include "scene/gltf_builder.h"
#include "scene/temp_dir.h"
#include "test_scenes.h"

namespace lr {
namespace {

RenderSettings settings(int size, int spp, int max_depth, uint64_t seed = 1) {
  RenderSettings rs;
  rs.width = rs.height = size;
  rs.spp = spp;
  rs.max_depth = max_depth;
  rs.seed = seed;
  rs.quiet = true;
  rs.threads = 2;
  return rs;
}

// An OBJ light quad at z = 0 whose winding faces +z, a white wall 1 m behind it (z = -1,
// facing +z), nothing else, black environment.
const char* k_lamp_obj = R"(mtllib lamp.mtl
v -0.2 -0.2 0
v 0.2 -0.2 0
v 0.2 0.2 0
v -0.2 0.2 0
v -3 -3 -1
v 3 -3 -1
v 3 3 -1
v -3 3 -1
usemtl lamp
f 1 2 3 4
usemtl wall
f 5 6 7 8
)";
const char* k_lamp_mtl = R"(newmtl lamp
Kd 0 0 0
Ke 10 10 10
newmtl wall
Kd 0.8 0.8 0.8
)";

// The MTL convention (and the glTF one): Ke leaves the front face. Behind the lamp the wall
// gets no light at all, and the lamp's back is black; --two-sided-emitters restores the
// other convention (the wall is lit).
TEST(ObjEmitters, OneSidedLampLeavesTheWallBehindItDark) {
  const test::TempDir dir("lamp");
  std::ofstream(dir.file("lamp.obj")) << k_lamp_obj;
  std::ofstream(dir.file("lamp.mtl")) << k_lamp_mtl;
  for (const bool two_sided : {false, true}) {
    LoadOptions options;
    options.two_sided_emitters = two_sided;
    const Scene scene = load_scene(dir.file("lamp.obj"), options);
    const Accel accel(scene);
    // From in front: the lamp in the middle, the wall around it.
    const Camera front = test::make_pinhole({0, 0, 2}, {0, 0, -1}, 0.5, 32, 32);
    const RenderResult a = render_image(accel, front, settings(32, 4, 4));
    EXPECT_FLOAT_EQ(a.image.at(16, 16).x, 10.0f);
    double wall = 0;
    for (int x = 0; x < 32; ++x) wall += a.image.at(x, 1).x + a.image.at(x, 30).x;
    // From between the lamp and the wall, looking at the lamp's back.
    const Camera behind = test::make_pinhole({0, 0, -0.5}, {0, 0, 1}, 0.2, 8, 8);
    const RenderResult b = render_image(accel, behind, settings(8, 4, 4));
    if (!two_sided) {
      EXPECT_EQ(wall, 0.0) << "light behind a one-sided emitter";
      EXPECT_EQ(b.image.at(4, 4).x, 0.0f);
    } else {
      EXPECT_GT(wall, 0.0);
      EXPECT_FLOAT_EQ(b.image.at(4, 4).x, 10.0f);
    }
  }
}

// A Cornell box as users bring it (McGuire's layout: the light a quad 1 cm below the
// ceiling, facing down): a 1 m room, white walls (Kd 0.7), the light 0.3 m square.
std::string cornell_obj() {
  std::string s = "mtllib box.mtl\n";
  int base = 1;
  auto quad = [&](const char* mtl, float ax, float ay, float az, float bx, float by, float bz, float cx, float cy,
                  float cz, float dx, float dy, float dz) {
    s += std::string("usemtl ") + mtl + "\n";
    char line[200];
    for (const auto& v : {std::array{ax, ay, az}, std::array{bx, by, bz}, std::array{cx, cy, cz}, std::array{dx, dy, dz}}) {
      std::snprintf(line, sizeof line, "v %g %g %g\n", v[0], v[1], v[2]);
      s += line;
    }
    std::snprintf(line, sizeof line, "f %d %d %d %d\n", base, base + 1, base + 2, base + 3);
    s += line;
    base += 4;
  };
  // Faces wound counter-clockwise seen from inside the room.
  quad("white", 0, 0, 0, 0, 0, 1, 1, 0, 1, 1, 0, 0);  // floor, faces +y
  quad("white", 0, 1, 0, 1, 1, 0, 1, 1, 1, 0, 1, 1);  // ceiling, faces -y
  quad("white", 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0);  // back wall z = 0, faces +z
  quad("white", 0, 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1);  // left x = 0, faces +x
  quad("white", 1, 0, 0, 1, 0, 1, 1, 1, 1, 1, 1, 0);  // right x = 1, faces -x
  quad("light", 0.35f, 0.99f, 0.35f, 0.65f, 0.99f, 0.35f, 0.65f, 0.99f, 0.65f, 0.35f, 0.99f, 0.65f);  // faces -y
  return s;
}

// Where the ceiling meets the light, the MTL convention puts no direct light: the light's
// front faces the room, its back the ceiling. The ceiling right beside the light (within
// 2 cm of its edge) then sees only the room's indirect light, like the rest of the ceiling,
// so it may not be brighter than the ceiling 10-20 cm away (10% margin for the light's
// black back, which hides part of the room from it, and for noise). Emission from both
// faces (the old behaviour, here --two-sided-emitters) makes the 1 cm gap glow: a halo
// several times brighter.
TEST(CornellBox, CeilingBesideTheLightIsNoBrighterThanTheRestOfTheCeiling) {
  const test::TempDir dir("cornell");
  std::ofstream(dir.file("box.obj")) << cornell_obj();
  std::ofstream(dir.file("box.mtl")) << "newmtl white\nKd 0.7 0.7 0.7\nnewmtl light\nKd 0 0 0\nKe 15 15 15\n";
  double ratio[2] = {0, 0};
  for (const bool two_sided : {false, true}) {
    LoadOptions options;
    options.two_sided_emitters = two_sided;
    const Scene scene = load_scene(dir.file("box.obj"), options);
    const Accel accel(scene);
    // Looking straight up at the ceiling from 0.6 m below it.
    PinholeCamera cam = test::make_pinhole({0.5, 0.4, 0.5}, {0.5, 1, 0.5}, 0.45, 48, 48);
    cam.world_from_camera = Mat4::look_at({0.5, 0.4, 0.5}, {0.5, 1, 0.5}, {0, 0, 1});
    const RenderResult r = render_image(accel, Camera(cam), settings(48, 64, 6));
    double ring = 0, far = 0;
    int n_ring = 0, n_far = 0;
    for (int y = 0; y < 48; ++y)
      for (int x = 0; x < 48; ++x) {
        // Where the pixel centre's ray meets the ceiling plane (the classes are symmetric
        // about the image centre, so the image's orientation does not matter).
        const double px = (2 * (x + 0.5) / 48 - 1) * 0.45, py = (1 - 2 * (y + 0.5) / 48) * 0.45;
        const Vec3d right = cam.world_from_camera.apply_vector({1, 0, 0}), up = cam.world_from_camera.apply_vector({0, 1, 0});
        const Vec3d d = Vec3d{0, 1, 0} + right * px + up * py;
        const Vec3d hit = Vec3d{0.5, 0.4, 0.5} + d * (0.6 / d.y);
        const double edge = std::max(std::abs(hit.x - 0.5), std::abs(hit.z - 0.5)) - 0.15;  // distance beyond the light
        const double v = r.image.at(x, y).y;
        if (edge > 0.005 && edge < 0.02) {
          ring += v;
          ++n_ring;
        } else if (edge > 0.1 && edge < 0.2) {
          far += v;
          ++n_far;
        }
      }
    ASSERT_GT(n_ring, 20);
    ASSERT_GT(n_far, 100);
    ratio[two_sided] = (ring / n_ring) / (far / n_far);
  }
  EXPECT_LT(ratio[0], 1.1) << "halo around a one-sided light";
  EXPECT_GT(ratio[1], 2.0) << ratio[0] << " " << ratio[1] << ": the test must see the halo of a two-sided light";
}

}  // namespace
}  // namespace lr

namespace lr {
namespace {

// A unit quad in z = 0 facing +z (counter-clockwise seen from +z), white Lambertian, with
// per-vertex COLOR_0 (normalised unsigned bytes, RGBA): red, green, blue and white corners,
// like Khronos' BoxVertexColors. `double_sided` sets the material's doubleSided.
std::string write_coloured_quad(const test::TempDir& dir, bool double_sided) {
  test::GltfBuilder b;
  const int pos = b.add_floats({-1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0}, "VEC3", 3);
  const std::vector<uint8_t> rgba = {255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 255, 255, 255, 255, 255, 255};
  const int col = b.add_accessor(b.add_view(rgba), test::k_ubyte, 4, "VEC4", ",\"normalized\":true");
  const std::vector<uint16_t> idx = {0, 1, 2, 0, 2, 3};
  const int ind = b.add_accessor(b.add_view(idx), test::k_ushort, 6, "SCALAR");
  b.materials.push_back(std::string(R"({"pbrMetallicRoughness":{"baseColorFactor":[1,1,1,1],"metallicFactor":0,)"
                                    R"("roughnessFactor":1},"extensions":{"KHR_materials_specular":{"specularFactor":0}})") +
                        (double_sided ? R"(,"doubleSided":true})" : "}"));
  b.extensions_used = {"KHR_materials_specular"};
  b.add_mesh("quad", "\"POSITION\":" + std::to_string(pos) + ",\"COLOR_0\":" + std::to_string(col), ind, 0);
  b.add_node(R"("mesh":0)");
  const std::string path = dir.file(double_sided ? "two.glb" : "one.glb");
  b.write_glb(path);
  return path;
}

// A white Lambertian under a uniform environment of radiance 1 reflects radiance equal to
// its albedo, here the interpolated vertex colour: each corner pixel shows its corner's
// colour.
TEST(VertexColors, Color0MultipliesTheBaseColour) {
  const test::TempDir dir("vcol");
  Scene scene = load_scene(write_coloured_quad(dir, true));
  scene.environment.constant = {1, 1, 1};
  const Accel accel(scene);
  const Camera camera = test::make_pinhole({0, 0, 1}, {0, 0, 0}, 1.0, 16, 16);  // sees exactly the quad
  const RenderResult r = render_image(accel, camera, settings(16, 16, 2));
  auto expect_rgb = [&](int x, int y, Rgb c, double tol) {
    const Rgb p = r.image.at(x, y);
    EXPECT_NEAR(p.x, c.x, tol) << x << "," << y;
    EXPECT_NEAR(p.y, c.y, tol) << x << "," << y;
    EXPECT_NEAR(p.z, c.z, tol) << x << "," << y;
  };
  // Image row 0 is the top (+y): vertex 3 (white) top left, 2 (blue) top right, 0 (red)
  // bottom left, 1 (green) bottom right. Corner pixels sit 1/32 of the side in from them.
  expect_rgb(0, 15, {1, 0, 0}, 0.12);
  expect_rgb(15, 15, {0, 1, 0}, 0.12);
  expect_rgb(15, 0, {0, 0, 1}, 0.12);
  expect_rgb(0, 0, {1, 1, 1}, 0.12);
  // The quad's diagonal runs from vertex 0 (red) to 2 (blue): colours interpolate over each
  // triangle, so the two pixels on it either side of the centre average to (red + blue) / 2.
  const Rgb centre = (r.image.at(7, 8) + r.image.at(8, 7)) * 0.5f;
  EXPECT_NEAR(centre.x, 0.5, 0.05);
  EXPECT_NEAR(centre.y, 0.0, 0.05);  // the pixels' footprints reach off the diagonal
  EXPECT_NEAR(centre.z, 0.5, 0.05);
}

// doubleSided false: from behind, the camera does not see the quad (the environment shows
// through), though it is opaque to the light (it casts a shadow from either side); from the
// front it is seen.
TEST(DoubleSided, SingleSidedQuadIsInvisibleFromBehind) {
  const test::TempDir dir("cull");
  for (const bool double_sided : {false, true}) {
    Scene scene = load_scene(write_coloured_quad(dir, double_sided));
    scene.environment.constant = {0.25f, 0.5f, 0.75f};
    const Accel accel(scene);
    const Camera behind = test::make_pinhole({0, 0, -1}, {0, 0, 0}, 0.5, 8, 8);
    const RenderResult b = render_image(accel, behind, settings(8, 4, 3));
    const Rgb p = b.image.at(4, 4);
    if (!double_sided) {
      EXPECT_FLOAT_EQ(p.x, 0.25f);
      EXPECT_FLOAT_EQ(p.z, 0.75f);
    } else {
      EXPECT_NE(p.z, 0.75f);
    }
    EXPECT_EQ(accel.occluded(Ray3f{{0, 0, -1}, {0, 0, 1}, 0, 5}, Visibility::CameraRay), double_sided);
    EXPECT_TRUE(accel.occluded(Ray3f{{0, 0, -1}, {0, 0, 1}, 0, 5}));  // a shadow from behind
    EXPECT_TRUE(accel.occluded(Ray3f{{0, 0, 1}, {0, 0, -1}, 0, 5}));  // the front is always there
    const auto hit = accel.intersect(Ray3f{{0.3f, 0.2f, 1}, {0, 0, -1}});
    ASSERT_TRUE(hit.has_value());
    EXPECT_TRUE(accel.interaction(Ray3f{{0.3f, 0.2f, 1}, {0, 0, -1}}, *hit).front_face);
  }
}

}  // namespace
}  // namespace lr
