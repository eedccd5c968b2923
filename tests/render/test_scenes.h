// Scenes built in code for the renderer tests.
#pragma once
#include <cmath>
#include <numbers>

#include "camera/camera.h"
#include "scene/scene.h"

namespace lr::test {

inline int add_material(Scene& scene, Material m) {
  scene.materials.push_back(std::move(m));
  return int(scene.materials.size()) - 1;
}

inline Material lambertian(Rgb albedo) {
  Material m;
  m.base_color = albedo;
  m.specular = 0;
  return m;
}

inline void add_mesh(Scene& scene, Mesh mesh) {
  scene.stats.triangles += mesh.indices.size() / 3;
  scene.meshes.push_back(std::move(mesh));
  scene.instances.push_back({int(scene.meshes.size()) - 1, Mat4::identity()});
}

// Quad p, p + a, p + a + b, p + b; front face (counter-clockwise) toward cross(a, b).
inline void add_quad(Scene& scene, Vec3f p, Vec3f a, Vec3f b, int material) {
  Mesh m;
  m.name = "quad";
  m.positions = {p, p + a, p + a + b, p + b};
  m.texcoords[0] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  m.indices = {0, 1, 2, 0, 2, 3};
  m.material = material;
  add_mesh(scene, std::move(m));
}

// Flat-shaded UV sphere (no vertex normals: shading normal = geometric normal).
inline void add_sphere(Scene& scene, Vec3f centre, float radius, int material, int rings = 24, int segments = 48) {
  Mesh m;
  m.name = "sphere";
  for (int i = 0; i <= rings; ++i) {
    const float theta = std::numbers::pi_v<float> * float(i) / float(rings);
    for (int j = 0; j < segments; ++j) {
      const float phi = 2 * std::numbers::pi_v<float> * float(j) / float(segments);
      m.positions.push_back(centre + Vec3f{std::sin(theta) * std::cos(phi), std::cos(theta),
                                           -std::sin(theta) * std::sin(phi)} * radius);
    }
  }
  auto at = [&](int i, int j) { return uint32_t(i * segments + (j % segments)); };
  for (int i = 0; i < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      // Outward-facing counter-clockwise triangles; the pole rows degenerate, skip those.
      if (i > 0) m.indices.insert(m.indices.end(), {at(i, j), at(i + 1, j), at(i, j + 1)});
      if (i + 1 < rings) m.indices.insert(m.indices.end(), {at(i, j + 1), at(i + 1, j), at(i + 1, j + 1)});
    }
  m.material = material;
  add_mesh(scene, std::move(m));
}

// Smooth-shaded UV sphere: the exact sphere normals at its vertices, interpolated between them.
inline void add_smooth_sphere(Scene& scene, Vec3d centre, double radius, int material, int rings, int segments) {
  Mesh m;
  m.name = "smooth sphere";
  for (int i = 0; i <= rings; ++i) {
    const double theta = std::numbers::pi * i / rings;
    for (int j = 0; j < segments; ++j) {
      const double phi = 2 * std::numbers::pi * j / segments;
      const Vec3d n{std::sin(theta) * std::cos(phi), std::cos(theta), -std::sin(theta) * std::sin(phi)};
      m.positions.push_back(vec_cast<float>(centre + n * radius));
      m.normals.push_back(vec_cast<float>(n));
    }
  }
  auto at = [&](int i, int j) { return uint32_t(i * segments + (j % segments)); };
  for (int i = 0; i < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      if (i > 0) m.indices.insert(m.indices.end(), {at(i, j), at(i + 1, j), at(i, j + 1)});
      if (i + 1 < rings) m.indices.insert(m.indices.end(), {at(i, j + 1), at(i + 1, j), at(i + 1, j + 1)});
    }
  m.material = material;
  add_mesh(scene, std::move(m));
}

// Axis-aligned box, outward counter-clockwise faces (a closed surface: glass bounds a volume).
inline void add_box(Scene& scene, Vec3f lo, Vec3f hi, int material) {
  const Vec3f d = hi - lo;
  add_quad(scene, {lo.x, lo.y, hi.z}, {d.x, 0, 0}, {0, d.y, 0}, material);   // +z
  add_quad(scene, {hi.x, lo.y, lo.z}, {-d.x, 0, 0}, {0, d.y, 0}, material);  // -z
  add_quad(scene, {hi.x, lo.y, hi.z}, {0, 0, -d.z}, {0, d.y, 0}, material);  // +x
  add_quad(scene, {lo.x, lo.y, lo.z}, {0, 0, d.z}, {0, d.y, 0}, material);   // -x
  add_quad(scene, {lo.x, hi.y, hi.z}, {d.x, 0, 0}, {0, 0, -d.z}, material);  // +y
  add_quad(scene, {lo.x, lo.y, lo.z}, {d.x, 0, 0}, {0, 0, d.z}, material);   // -y
}

// Clear glass (KHR_materials_transmission 1 + KHR_materials_volume): a solid of index ior.
inline Material glass(float roughness, float ior = 1.5f) {
  Material m;
  m.base_color = {1, 1, 1};
  m.roughness = roughness;
  m.transmission = 1;
  m.ior = ior;
  m.thin_walled = false;
  return m;
}

inline PinholeCamera make_pinhole(Vec3d from, Vec3d at, double tan_half_width, int width, int height) {
  PinholeCamera c;
  c.world_from_camera = Mat4::look_at(from, at, {0, 1, 0});
  c.tan_half_width = tan_half_width;
  c.tan_half_height = tan_half_width * double(height) / double(width);
  c.film.width_px = width;
  c.film.height_px = height;
  return c;
}

}  // namespace lr::test
