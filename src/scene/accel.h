// Embree 3 acceleration structure over a Scene: one device (errors become exceptions),
// one triangle geometry per mesh placement, instances for large meshes placed more than once.
#pragma once
#include <bit>
#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>

#include "core/vec.h"
#include "scene/scene.h"

namespace lr {

struct Ray3f {
  Vec3f origin;
  Vec3f direction;  // need not be unit length; t is in units of |direction|
  float t_min = 0;
  float t_max = 3.0e38f;
};

struct Hit {
  float t = 0;
  uint32_t instance = 0;   // index into Scene::instances
  uint32_t triangle = 0;   // triangle index within the mesh
  Vec2f barycentric;       // Embree's (u, v): p = (1-u-v) p0 + u p1 + v p2
};

// Local geometry at a hit, in world space.
struct SurfaceInteraction {
  Vec3f position;
  Vec3f geometric_normal;  // unit, faces the incoming ray side (flipped toward -ray)
  Vec3f shading_normal;    // unit, same hemisphere as geometric_normal
  Vec2f uv[2];
  Rgb vertex_color{1, 1, 1};  // interpolated Mesh::colors (1 without them)
  int material = -1;
  int mesh = -1;
  uint32_t triangle = 0;
  uint32_t instance = 0;
  bool front_face = true;  // the ray hit the side the winding order calls front
};

struct AccelOptions {
  // A mesh placed several times is baked into world space once per placement (one BVH level:
  // measured 36% faster traversal on scenes/dof.gltf than two-level instancing) unless the
  // copies would add more than this many triangles; then it becomes one Embree INSTANCE
  // prototype (memory stays bounded for heavily repeated meshes). 0 = always instance.
  uint64_t bake_max_extra_triangles = 262144;
};

// Which faces of single-sided materials (glTF doubleSided false, not glass) a ray meets.
// The camera does not see them from behind (a room's one-sided walls let it look in, as
// glTF's back-face culling means); to every other ray they are opaque from both sides, so
// that visibility is reciprocal and paths traced from the lights (--integrator light,
// bdpt) are the paths traced from the camera. A segment the camera sees is traced either
// from the camera (CameraRay: back faces skipped) or from its scene end toward the camera
// (TowardCamera: the same faces skipped, which that ray meets from the front).
enum class Visibility : uint8_t { Scene, CameraRay, TowardCamera };

class Accel {
 public:
  // The scene must outlive the Accel.
  explicit Accel(const Scene& scene, const AccelOptions& options = {});
  ~Accel();
  Accel(const Accel&) = delete;
  Accel& operator=(const Accel&) = delete;

  // Closest hit; alpha-masked texels are skipped.
  std::optional<Hit> intersect(const Ray3f& ray, Visibility visibility = Visibility::Scene) const;
  // Closest hits of a batch of coherent camera rays (neighbouring pixels), traced as one
  // Embree ray stream flagged coherent, which Embree traces in SIMD packets. The same hits
  // as intersect(ray, Visibility::CameraRay) ray by ray. hits.size() == rays.size() <=
  // kCoherentBatchMax.
  static constexpr size_t kCoherentBatchMax = 64;
  void intersect_coherent(std::span<const Ray3f> rays, std::span<std::optional<Hit>> hits) const;
  bool occluded(const Ray3f& ray, Visibility visibility = Visibility::Scene) const;
  // Independent incoherent scene rays (the continuation or shadow rays of several paths), traced
  // as one Embree ray stream, flagged incoherent: per ray x1.37 (intersect) and x1.57
  // (occluded) Embree's rate for one call per ray on lensbench's surface rays (ray_bench).
  // The same results as intersect() / occluded() ray by ray, to the bit (flagged coherent,
  // they differ). hits (blocked) has rays.size() <= kCoherentBatchMax entries.
  void intersect_each(std::span<const Ray3f> rays, std::span<std::optional<Hit>> hits) const;
  void occluded_each(std::span<const Ray3f> rays, std::span<bool> blocked) const;
  // (Out of line and kept out of the constructor's inlining: the constructor precomputes
  // face normals through it, which must be the bits a hit gets.)
  [[gnu::noipa]] SurfaceInteraction interaction(const Ray3f& ray, const Hit& hit) const;
  // Whether a camera ray arriving at si (an interaction() of this Accel) from the side
  // toward_camera points to meets its surface: false only for a single-sided material seen
  // from behind (Visibility).
  bool camera_sees(const SurfaceInteraction& si, Vec3f toward_camera) const;
  const Scene& scene() const;
  // World-space bounds of everything.
  Vec3f bounds_min() const;
  Vec3f bounds_max() const;

 private:
  void precompute_face_normals(size_t instance);
  struct Impl;
  std::unique_ptr<Impl> m_impl;
};

// Offset a ray origin along the geometric normal by an amount scaled to the position's
// magnitude, so that a new ray does not re-hit the surface it leaves (no acne). Wächter and
// Binder, "A Fast and Robust Method for Avoiding Self-Intersection", Ray Tracing Gems ch. 6:
// move the origin a fixed number of ulps along the normal (an offset relative to the
// position's magnitude, because float spacing is), with an absolute offset near zero where
// ulps vanish. Inline: every path vertex takes one, and a call clobbers the caller's vector
// registers.
inline Vec3f offset_ray_origin(Vec3f p, Vec3f ng, Vec3f direction) {
  constexpr float k_origin = 1.0f / 32.0f;
  constexpr float k_float_scale = 1.0f / 65536.0f;
  constexpr float k_int_scale = 256.0f;
  const Vec3f n = dot(ng, direction) < 0 ? -ng : ng;
  Vec3f out;
  for (int i = 0; i < 3; ++i) {
    const int of = int(k_int_scale * n[i]);
    const int32_t bits = std::bit_cast<int32_t>(p[i]);
    const float pi = std::bit_cast<float>(bits + (p[i] < 0 ? -of : of));
    out[i] = std::fabs(p[i]) < k_origin ? p[i] + k_float_scale * n[i] : pi;
  }
  return out;
}

}  // namespace lr
