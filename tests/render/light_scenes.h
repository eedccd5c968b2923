// Scenes, cameras and the image comparison shared by the light-transport tests (light
// tracing, bidirectional path tracing): each integrator converges to the path tracer's image.
#pragma once
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <memory>

#include "block_stats.h"
#include "camera/camera_factory.h"
#include "camera/camera_importance.h"
#include "lens_files/lens_file.h"
#include "optics/lens_analysis.h"
#include "optics/lens_system.h"
#include "render/renderer.h"
#include "scene/accel.h"
#include "test_scenes.h"

namespace lr::light_test {

using test::add_material;
using test::add_quad;
using test::add_sphere;
using test::lambertian;
using test::make_pinhole;

constexpr int kSize = 32, kBlock = 8, kBlocks = (kSize / kBlock) * (kSize / kBlock);

// A corner of a room lit by a one-sided area lamp, a point light and a spot light: diffuse,
// glossy (GGX layer over a Lambertian base) and rough metal surfaces, nothing a camera
// sees that only a delta lobe could show (light tracing cannot join those vertices).
inline Scene lit_room() {
  Scene s;
  const int white = add_material(s, lambertian({0.7f, 0.7f, 0.7f}));
  const int red = add_material(s, lambertian({0.7f, 0.15f, 0.1f}));
  Material glossy;
  glossy.base_color = {0.2f, 0.4f, 0.8f};
  glossy.roughness = 0.4f;
  const int ball = add_material(s, glossy);
  Material metal;
  metal.base_color = {0.9f, 0.8f, 0.5f};
  metal.metallic = 1;
  metal.roughness = 0.5f;
  const int gold = add_material(s, metal);
  Material lamp;
  lamp.base_color = {0, 0, 0};
  lamp.emissive = {8, 8, 6};
  lamp.double_sided = false;
  const int light = add_material(s, lamp);
  add_quad(s, {-2, 0, 2}, {4, 0, 0}, {0, 0, -4}, white);     // floor, faces +y
  add_quad(s, {-2, 0, -1.5f}, {4, 0, 0}, {0, 3, 0}, white);  // back wall, faces +z
  add_quad(s, {-1.5f, 0, 2}, {0, 0, -4}, {0, 3, 0}, red);    // left wall, faces +x
  add_sphere(s, {-0.4f, 0.45f, -0.3f}, 0.45f, ball, 12, 24);
  add_sphere(s, {0.6f, 0.3f, 0.3f}, 0.3f, gold, 12, 24);
  add_quad(s, {-0.4f, 2.2f, -0.6f}, {0.8f, 0, 0}, {0, 0, 0.8f}, light);  // faces -y
  PunctualLight point;
  point.type = PunctualLight::Type::Point;
  point.color = {1, 0.9f, 0.7f};
  point.intensity = 1.5f;
  point.position = {1.0f, 1.6f, 0.8f};
  s.lights.push_back(point);
  PunctualLight spot = point;
  spot.type = PunctualLight::Type::Spot;
  spot.color = {0.6f, 0.8f, 1.0f};
  spot.intensity = 4;
  spot.position = {-1.0f, 2.0f, 1.0f};
  spot.direction = normalize(Vec3f{0.6f, -1.0f, -0.6f});
  spot.inner_cone_rad = 0.2f;
  spot.outer_cone_rad = 0.45f;
  s.lights.push_back(spot);
  return s;
}

// The room with a mirror sphere and a smooth glass sphere in view and an environment: the
// camera's share of light tracing takes the paths the joins cannot (delta first vertices,
// the environment), the light tracer the caustics on the walls and floor.
inline Scene specular_room() {
  Scene s = lit_room();
  // No point or spot light: their caustics are the light tracer's alone (the path tracer
  // cannot hit a point), so the two images would differ (see the mirror-ceiling test).
  s.lights.clear();
  s.environment.constant = {0.1f, 0.12f, 0.15f};
  Material chrome;
  chrome.base_color = {0.95f, 0.93f, 0.9f};
  chrome.metallic = 1;
  chrome.roughness = 0;
  add_sphere(s, {0.2f, 0.35f, 0.9f}, 0.35f, add_material(s, chrome), 12, 24);
  add_sphere(s, {-0.7f, 0.3f, 0.9f}, 0.3f, add_material(s, test::glass(0)), 12, 24);
  return s;
}

// A diffuse Cornell box, 2 m on a side (z from -1 to 1 with its open side toward +z), lit by
// a one-sided 0.5 m ceiling lamp: white floor, ceiling and back wall, red left wall, green
// right wall, and a white slab 0.6 m above the floor that shadows it.
inline Scene cornell_box() {
  Scene s;
  const int white = add_material(s, lambertian({0.73f, 0.73f, 0.73f}));
  const int red = add_material(s, lambertian({0.63f, 0.06f, 0.05f}));
  const int green = add_material(s, lambertian({0.14f, 0.45f, 0.09f}));
  add_quad(s, {-1, 0, 1}, {2, 0, 0}, {0, 0, -2}, white);                 // floor, faces +y
  add_quad(s, {-1, 2, -1}, {2, 0, 0}, {0, 0, 2}, white);                 // ceiling, faces -y
  add_quad(s, {-1, 0, -1}, {2, 0, 0}, {0, 2, 0}, white);                 // back wall, faces +z
  add_quad(s, {-1, 0, 1}, {0, 0, -2}, {0, 2, 0}, red);                   // left wall, faces +x
  add_quad(s, {1, 0, -1}, {0, 0, 2}, {0, 2, 0}, green);                  // right wall, faces -x
  add_quad(s, {-0.5f, 0.6f, 0.2f}, {0.5f, 0, 0}, {0, 0, -0.5f}, white);  // slab, faces +y
  Material lamp;
  lamp.base_color = {0, 0, 0};
  lamp.emissive = {12, 11, 9};
  lamp.double_sided = false;
  add_quad(s, {-0.25f, 1.999f, -0.25f}, {0.5f, 0, 0}, {0, 0, 0.5f}, add_material(s, lamp));  // faces -y
  return s;
}

inline const Vec3d kFrom{0.2, 1.1, 3.5}, kAt{0, 0.7, 0};

inline ThinLensCamera thin_lens_camera() {
  const PinholeCamera p = make_pinhole(kFrom, kAt, 0.45, kSize, kSize);
  ThinLensCamera c;
  c.world_from_camera = p.world_from_camera;
  c.tan_half_width = p.tan_half_width;
  c.tan_half_height = p.tan_half_height;
  c.film = p.film;
  c.aperture_radius_m = 0.08;
  c.focus_distance_m = 3.0;
  return c;
}

inline RealisticCamera realistic_camera() {
  auto lens = std::make_shared<LensSystem>(load_lens_file("lenses/dgauss.dat"), 36.36);
  lens->set_film_distance_mm(film_distance_for_focus(*lens, 3.5));
  FilmGeometry film;
  film.width_px = kSize;
  film.height_px = kSize;
  film.diagonal_mm = 30;
  RealisticCamera camera =
      make_realistic_camera(Mat4::look_at(kFrom, kAt, {0, 1, 0}), lens, film, LensSampling::RearElement);
  add_entrance_pupil_bounds(camera);  // once for the many renders of a test
  return camera;
}

// The 16 mm fisheye focused at 3.5 m: the room, its corners and the environment beyond them
// in one frame.
inline RealisticCamera fisheye_camera() {
  auto lens = std::make_shared<LensSystem>(load_lens_file("lenses/fisheye.16mm.dat"), 20.0);
  lens->set_film_distance_mm(film_distance_for_focus(*lens, 3.5));
  FilmGeometry film;
  film.width_px = film.height_px = kSize;
  film.diagonal_mm = 30;
  RealisticCamera camera =
      make_realistic_camera(Mat4::look_at(kFrom, kAt, {0, 1, 0}), lens, film, LensSampling::RearElement);
  add_entrance_pupil_bounds(camera);
  return camera;
}

inline RenderSettings settings(Integrator integrator, uint64_t seed, int spp) {
  RenderSettings rs;
  rs.width = rs.height = kSize;
  rs.spp = spp;
  rs.max_depth = 4;
  rs.seed = seed;
  rs.threads = 2;
  rs.quiet = true;
  rs.integrator = integrator;
  return rs;
}

// The pixels of two images of kSize x kSize that differ in any bit.
inline size_t differing_pixels(const ImageRgb& a, const ImageRgb& b) {
  size_t differing = 0;
  for (int y = 0; y < kSize; ++y)
    for (int x = 0; x < kSize; ++x) differing += std::memcmp(&a.at(x, y), &b.at(x, y), sizeof(Rgb)) != 0;
  return differing;
}

// z-test per block, |z| < 4.5: with 16 render-to-render samples per integrator the statistic
// is close to t-distributed (about 30 dof), P(|t| > 4.5) ~ 1e-4 per block.
inline void expect_same_image(Integrator integrator, const Camera& camera, int spp_path, int spp_other,
                              const Scene& scene = lit_room()) {
  const Accel accel(scene);
  constexpr int kSeeds = 16;
  auto blocks = [&](Integrator integrator, int spp) {
    return test::render_blocks(kSeeds, 7000, kBlock, [&](uint64_t seed) {
      return render_image(accel, camera, settings(integrator, seed, spp)).image;
    });
  };
  const test::BlockStats path = blocks(Integrator::Path, spp_path), light = blocks(integrator, spp_other);
  double mean_path = 0, mean_light = 0;
  for (size_t b = 0; b < path.mean.size(); ++b) {
    EXPECT_LT(std::abs(test::block_z(light, path, b)), 4.5)
        << "block " << b << ": path " << path.mean[b] << " +- " << path.stderr_[b] << ", "
        << integrator_name(integrator) << " " << light.mean[b] << " +- " << light.stderr_[b];
    mean_path += path.mean[b] / kBlocks;
    mean_light += light.mean[b] / kBlocks;
  }
  EXPECT_GT(mean_path, 0.0);
  EXPECT_NEAR(mean_light / mean_path, 1.0, 0.03);
}

// A white furnace: a Lambertian sphere of albedo a under a constant environment L reflects
// a L everywhere (nothing else to see, no occlusion: every path of any length ends in the
// environment after one bounce or more, and the sphere is convex, so one bounce). The
// environment is the only light: escapes, environment samples and light paths from the disk
// beyond the scene joined to the camera share it.
inline void expect_white_furnace(Integrator integrator) {
  Scene s;
  constexpr float kAlbedo = 0.6f, kL = 1.5f;
  add_sphere(s, {0, 0, 0}, 1.0f, add_material(s, lambertian({kAlbedo, kAlbedo, kAlbedo})), 48, 96);
  s.environment.constant = {kL, kL, kL};
  const Accel accel(s);
  const PinholeCamera camera = make_pinhole({0, 0, 4}, {0, 0, 0}, 0.2, kSize, kSize);
  RenderSettings rs = settings(integrator, 2, 64);
  rs.max_depth = 5;
  const RenderResult r = render_image(accel, camera, rs);
  double sum = 0;
  int n = 0;
  for (int y = 12; y < 20; ++y)
    for (int x = 12; x < 20; ++x, ++n) sum += r.image.at(x, y).y;  // well inside the sphere's disk
  EXPECT_NEAR(sum / n / (kAlbedo * kL), 1.0, 0.02);
  EXPECT_NEAR(r.image.at(0, 0).y / kL, 1.0, 1e-4);  // the environment seen directly
}

}  // namespace lr::light_test
