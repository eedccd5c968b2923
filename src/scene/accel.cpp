// Embree 3 scene: meshes are baked into world space (one BVH level, fastest traversal),
// except large meshes placed more than once, which become one prototype scene plus
// instances (AccelOptions).
#include "scene/accel.h"

#include <embree3/rtcore.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/denormals.h"
#include "core/error.h"
#include "scene/texture.h"

namespace lr {
namespace {

// Build quality: MEDIUM. Measured here (Embree 3.13.5, one thread, incoherent rays from
// random points over a ground plane with 40 tessellated spheres): 18k triangles 7.0 vs 6.9
// Mrays/s, 1M triangles 3.4 vs 3.4 Mrays/s, MEDIUM vs HIGH; DESIGN.md §6 reports the same
// traversal speed and a 3-4x slower HIGH build. HIGH buys nothing measurable for these
// scenes, so the cheaper build wins; RTC_SCENE_FLAG_ROBUST gives the robustness.
constexpr RTCBuildQuality k_build_quality = RTC_BUILD_QUALITY_MEDIUM;

// Data the hit filter needs, one per Embree triangle geometry whose material is alpha
// masked or single-sided.
struct FilterGeometry {
  const Scene* scene = nullptr;
  const Material* material = nullptr;
  const Mesh* mesh = nullptr;
  bool alpha = false;      // alphaMode MASK or BLEND
  bool single_sided = false;  // doubleSided false (and not glass): camera rays skip back faces
  // The front face is the side Embree's geometric normal points to, unless the vertices
  // were baked through a mirroring transform (glTF: the winding that means front flips).
  bool front_is_reversed = false;
};

// Stochastic transparency for alphaMode BLEND: a hash of (primitive, barycentrics) gives a
// threshold uniform in [0, 1), so a point is seen with probability alpha and the camera
// ray and the shadow ray through the same point agree (deterministic, no RNG state).
float blend_threshold(unsigned prim, float u, float v) {
  uint32_t h = prim * 0x9E3779B9u ^ std::bit_cast<uint32_t>(u) * 0x85EBCA6Bu ^ std::bit_cast<uint32_t>(v) * 0xC2B2AE35u;
  h ^= h >> 16;
  h *= 0x7FEB352Du;
  h ^= h >> 15;
  h *= 0x846CA68Bu;
  h ^= h >> 16;
  return float(h >> 8) * (1.0f / 16777216.0f);
}

// The intersect context every query passes to Embree, which hands it to the filter.
struct VisibilityContext {
  RTCIntersectContext embree;  // first, so that Embree's pointer to it is one to this
  Visibility visibility = Visibility::Scene;
};

VisibilityContext make_context(Visibility visibility, RTCIntersectContextFlags flags = RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT) {
  VisibilityContext c;
  rtcInitIntersectContext(&c.embree);
  c.embree.flags = flags;
  c.visibility = visibility;
  return c;
}

// Intersection and occlusion filter: rejects the hits on single-sided materials that the
// query's Visibility skips (accel.h: the camera's view of a back face) and on texels whose
// alpha is below the cutoff. Embree passes the ray and the hit in the space of the geometry
// (an instance's object space), so the orientation test is the same for baked and
// instanced meshes.
void hit_filter(const RTCFilterFunctionNArguments* args) {
  const auto* g = static_cast<const FilterGeometry*>(args->geometryUserPtr);
  const Visibility visibility = reinterpret_cast<const VisibilityContext*>(args->context)->visibility;
  const Mesh& mesh = *g->mesh;
  for (unsigned i = 0; i < args->N; ++i) {
    if (args->valid[i] != -1) continue;
    if (g->single_sided && visibility != Visibility::Scene) {
      const float d = RTCRayN_dir_x(args->ray, args->N, i) * RTCHitN_Ng_x(args->hit, args->N, i) +
                      RTCRayN_dir_y(args->ray, args->N, i) * RTCHitN_Ng_y(args->hit, args->N, i) +
                      RTCRayN_dir_z(args->ray, args->N, i) * RTCHitN_Ng_z(args->hit, args->N, i);
      // Front face: the ray travels against the front normal. A ray toward the camera meets
      // from the front what the camera's ray along the same line meets from behind.
      const bool front = g->front_is_reversed ? d > 0 : d < 0;
      if (front != (visibility == Visibility::CameraRay)) {
        args->valid[i] = 0;
        continue;
      }
    }
    if (!g->alpha) continue;
    const unsigned prim = RTCHitN_primID(args->hit, args->N, i);
    const float u = RTCHitN_u(args->hit, args->N, i), v = RTCHitN_v(args->hit, args->N, i);
    const uint32_t* tri = &mesh.indices[size_t(prim) * 3];
    Vec2f uv[2];
    for (int s = 0; s < 2; ++s) {
      const auto& tc = mesh.texcoords[s];
      if (tc.empty()) continue;
      uv[s] = tc[tri[0]] * (1 - u - v) + tc[tri[1]] * u + tc[tri[2]] * v;
    }
    float alpha = lookup_base_alpha(*g->scene, *g->material, uv);
    if (!mesh.color_alphas.empty())
      alpha *= mesh.color_alphas[tri[0]] * (1 - u - v) + mesh.color_alphas[tri[1]] * u + mesh.color_alphas[tri[2]] * v;
    const float threshold = g->material->alpha_mode == AlphaMode::Mask ? g->material->alpha_cutoff
                                                                       : blend_threshold(prim, u, v);
    if (alpha < threshold) args->valid[i] = 0;
  }
}

Vec3f load_vertex(const float* v, uint32_t i) { return {v[3 * i], v[3 * i + 1], v[3 * i + 2]}; }

}  // namespace

struct Accel::Impl {
  // What interaction() needs per Scene::instances entry.
  // The fields a hit reads come first, one cache line, and point straight at the mesh's
  // arrays: the chain of dependent loads from a hit to its vertices is what interaction()
  // waits on.
  struct InstanceData {
    const uint32_t* indices = nullptr;  // the mesh's triangles
    const float* vertices = nullptr;    // Embree's buffer: world space if baked, else object space
    // Vertex normals: in world space for baked instances (the normal matrix applied once at
    // build, exact because it is linear), else the mesh's, and normal_matrix applies per hit;
    // null without normals.
    const Vec3f* normals = nullptr;
    const Vec2f* texcoords[2] = {nullptr, nullptr};  // null where the mesh has no such set
    const Rgb* colors = nullptr;                     // null without vertex colours
    // Baked: each triangle's unit geometric normal by its winding order, precomputed by
    // interaction() itself (a hit then waits on one load instead of a square root and a
    // division), NaN where it is computed per hit (Accel::precompute_face_normals); null
    // when not baked.
    const Vec3f* face_normals = nullptr;
    int material = -1;
    int mesh_index = -1;
    bool baked = true;
    bool world_normals = false;  // normals are in world space
    // The transform mirrors (negative determinant): the winding order that means front is
    // reversed in world space (glTF 2.0, 3.7.4 "Transformations").
    bool mirrored = false;
    float world_from_object[12];  // row-major 3x4; used when !baked
    float normal_matrix[9];       // inverse transpose of the 3x3 part, row-major
  };

  const Scene* scene = nullptr;
  RTCDevice device = nullptr;
  RTCScene top = nullptr;
  std::vector<RTCScene> prototypes;  // per mesh; null if the mesh is baked or unused
  std::vector<const float*> prototype_vertices;
  std::vector<InstanceData> instances;
  std::vector<FilterGeometry> filter_geometries;  // stable: reserved before use
  std::vector<std::vector<Vec3f>> baked_normals;  // per instance (empty unless baked with normals)
  std::vector<std::vector<Vec3f>> face_normals;   // per instance (empty unless baked)
  Vec3f lower, upper;

  std::mutex error_mutex;
  std::string error;  // first Embree error; turned into an exception after each build step

  static void on_error(void* user, RTCError code, const char* message) {
    auto* self = static_cast<Impl*>(user);
    std::lock_guard lock(self->error_mutex);
    if (self->error.empty())
      self->error = "Embree error " + std::to_string(int(code)) + ": " + (message ? message : "(no message)");
  }
  void throw_if_error() {
    std::lock_guard lock(error_mutex);
    if (!error.empty()) throw std::runtime_error(error);
  }

  ~Impl() {
    for (RTCScene s : prototypes)
      if (s) rtcReleaseScene(s);
    if (top) rtcReleaseScene(top);
    if (device) rtcReleaseDevice(device);
  }

  // One triangle geometry; vertices already in the space the geometry lives in (`mirrored`:
  // baked through a transform with negative determinant).
  RTCGeometry make_triangles(const Mesh& mesh, const std::vector<Vec3f>& vertices, bool mirrored,
                             const float** out_vertices) {
    RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    // rtcSetNewGeometryBuffer pads the allocation as Embree's SSE loads require.
    auto* v = static_cast<float*>(
        rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), vertices.size()));
    auto* idx = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                               3 * sizeof(uint32_t), mesh.indices.size() / 3));
    throw_if_error();
    std::memcpy(v, vertices.data(), vertices.size() * sizeof(Vec3f));
    std::memcpy(idx, mesh.indices.data(), mesh.indices.size() * sizeof(uint32_t));
    rtcSetGeometryBuildQuality(g, k_build_quality);
    if (mesh.material >= 0) {
      const Material& m = scene->materials[size_t(mesh.material)];
      const bool alpha = m.alpha_mode != AlphaMode::Opaque;
      // Glass is seen from both sides: a path inside must be able to leave.
      const bool single_sided = !m.double_sided && !m.is_glass();
      if (alpha || single_sided) {
        filter_geometries.push_back({scene, &m, &mesh, alpha, single_sided, mirrored});
        rtcSetGeometryUserData(g, &filter_geometries.back());
        rtcSetGeometryIntersectFilterFunction(g, hit_filter);
        rtcSetGeometryOccludedFilterFunction(g, hit_filter);
      }
    }
    rtcCommitGeometry(g);
    throw_if_error();
    *out_vertices = v;
    return g;
  }

  RTCScene new_scene() {
    RTCScene s = rtcNewScene(device);
    rtcSetSceneFlags(s, RTC_SCENE_FLAG_ROBUST);
    rtcSetSceneBuildQuality(s, k_build_quality);
    return s;
  }
};

Accel::Accel(const Scene& scene, const AccelOptions& options) : m_impl(std::make_unique<Impl>()) {
  Impl& im = *m_impl;
  im.scene = &scene;
  im.device = rtcNewDevice(nullptr);
  if (!im.device)
    throw std::runtime_error("Embree: cannot create device (error " + std::to_string(int(rtcGetDeviceError(nullptr))) + ")");
  rtcSetDeviceErrorFunction(im.device, &Impl::on_error, &im);

  const size_t n_meshes = scene.meshes.size();
  std::vector<int> uses(n_meshes, 0);
  for (const MeshInstance& inst : scene.instances) {
    LR_CHECK(inst.mesh >= 0 && size_t(inst.mesh) < n_meshes);
    ++uses[size_t(inst.mesh)];
  }
  // Upper bound on filtered geometries, so pointers into the vector stay valid.
  im.filter_geometries.reserve(n_meshes + scene.instances.size());
  im.prototypes.assign(n_meshes, nullptr);
  im.prototype_vertices.assign(n_meshes, nullptr);

  im.top = im.new_scene();
  im.instances.resize(scene.instances.size());
  im.baked_normals.resize(scene.instances.size());
  im.face_normals.resize(scene.instances.size());
  std::vector<Vec3f> scratch;
  for (size_t i = 0; i < scene.instances.size(); ++i) {
    const MeshInstance& inst = scene.instances[i];
    const Mesh& mesh = scene.meshes[size_t(inst.mesh)];
    Impl::InstanceData& d = im.instances[i];
    d.indices = mesh.indices.data();
    d.normals = mesh.normals.empty() ? nullptr : mesh.normals.data();
    for (int set = 0; set < 2; ++set) d.texcoords[set] = mesh.texcoords[set].empty() ? nullptr : mesh.texcoords[set].data();
    d.colors = mesh.colors.empty() ? nullptr : mesh.colors.data();
    d.material = mesh.material;
    d.mesh_index = inst.mesh;
    LR_CHECK(inst.world_from_object.is_finite());
    const Mat4& m = inst.world_from_object;
    const Mat4 inv = inverse_affine(m);
    d.mirrored = m.determinant3x3() < 0;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) d.world_from_object[r * 4 + c] = float(m.m[r][c]);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) d.normal_matrix[r * 3 + c] = float(inv.m[c][r]);
    if (mesh.indices.empty()) continue;  // nothing to hit; keeps its slot for the ids

    RTCGeometry g = nullptr;
    const uint64_t extra = uint64_t(mesh.indices.size() / 3) * uint64_t(uses[size_t(inst.mesh)] - 1);
    if (uses[size_t(inst.mesh)] == 1 || extra <= options.bake_max_extra_triangles) {
      scratch.resize(mesh.positions.size());
      for (size_t k = 0; k < scratch.size(); ++k)
        scratch[k] = vec_cast<float>(m.apply_point(vec_cast<double>(mesh.positions[k])));
      g = im.make_triangles(mesh, scratch, d.mirrored, &d.vertices);
      d.baked = true;
      if (!mesh.normals.empty()) {
        std::vector<Vec3f>& normals = im.baked_normals[i];
        normals.resize(mesh.normals.size());
        const float* nm = d.normal_matrix;
        for (size_t k = 0; k < normals.size(); ++k) {
          const Vec3f n = mesh.normals[k];
          normals[k] = {nm[0] * n.x + nm[1] * n.y + nm[2] * n.z, nm[3] * n.x + nm[4] * n.y + nm[5] * n.z,
                        nm[6] * n.x + nm[7] * n.y + nm[8] * n.z};
        }
        d.normals = normals.data();
        d.world_normals = true;
      }
    } else {
      RTCScene& proto = im.prototypes[size_t(inst.mesh)];
      if (!proto) {
        proto = im.new_scene();
        RTCGeometry tri = im.make_triangles(mesh, mesh.positions, false, &im.prototype_vertices[size_t(inst.mesh)]);
        rtcAttachGeometryByID(proto, tri, 0);
        rtcReleaseGeometry(tri);
        rtcCommitScene(proto);
        im.throw_if_error();
      }
      g = rtcNewGeometry(im.device, RTC_GEOMETRY_TYPE_INSTANCE);
      rtcSetGeometryInstancedScene(g, proto);
      rtcSetGeometryTransform(g, 0, RTC_FORMAT_FLOAT3X4_ROW_MAJOR, d.world_from_object);
      rtcCommitGeometry(g);
      d.vertices = im.prototype_vertices[size_t(inst.mesh)];
      d.baked = false;
    }
    // The instance index is the geometry id, so a hit names its Scene::instances entry.
    rtcAttachGeometryByID(im.top, g, unsigned(i));
    rtcReleaseGeometry(g);
    im.throw_if_error();
  }
  rtcCommitScene(im.top);
  im.throw_if_error();
  for (size_t i = 0; i < scene.instances.size(); ++i)
    if (im.instances[i].baked && im.instances[i].indices) precompute_face_normals(i);

  RTCBounds b;
  rtcGetSceneBounds(im.top, &b);
  if (b.lower_x <= b.upper_x) {
    im.lower = {b.lower_x, b.lower_y, b.lower_z};
    im.upper = {b.upper_x, b.upper_y, b.upper_z};
  }
}

Accel::~Accel() = default;

namespace {

void set_ray_hit(const Ray3f& ray, RTCRayHit& rh) {
  rh.ray.org_x = ray.origin.x;
  rh.ray.org_y = ray.origin.y;
  rh.ray.org_z = ray.origin.z;
  rh.ray.tnear = ray.t_min;
  rh.ray.dir_x = ray.direction.x;
  rh.ray.dir_y = ray.direction.y;
  rh.ray.dir_z = ray.direction.z;
  rh.ray.time = 0;
  rh.ray.tfar = ray.t_max;
  rh.ray.mask = ~0u;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
}

void set_ray(const Ray3f& ray, RTCRay& r) {
  r.org_x = ray.origin.x;
  r.org_y = ray.origin.y;
  r.org_z = ray.origin.z;
  r.tnear = ray.t_min;
  r.dir_x = ray.direction.x;
  r.dir_y = ray.direction.y;
  r.dir_z = ray.direction.z;
  r.time = 0;
  r.tfar = ray.t_max;
  r.mask = ~0u;
  r.id = 0;
  r.flags = 0;
}

// Embree sets tfar to -inf when something blocks the ray.
bool is_blocked(const RTCRay& r) { return r.tfar < 0; }

std::optional<Hit> hit_of(const RTCRayHit& rh) {
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return std::nullopt;
  Hit hit;
  hit.t = rh.ray.tfar;
  hit.instance = rh.hit.instID[0] != RTC_INVALID_GEOMETRY_ID ? rh.hit.instID[0] : rh.hit.geomID;
  hit.triangle = rh.hit.primID;
  hit.barycentric = {rh.hit.u, rh.hit.v};
  return hit;
}

}  // namespace

std::optional<Hit> Accel::intersect(const Ray3f& ray, Visibility visibility) const {
  // Single rays traverse the same way whatever the coherence flag (it steers Embree's
  // ray-stream APIs only).
  VisibilityContext context = make_context(visibility);
  RTCRayHit rh;
  set_ray_hit(ray, rh);
  rtcIntersect1(m_impl->top, &context.embree, &rh);
  return hit_of(rh);
}

void Accel::intersect_coherent(std::span<const Ray3f> rays, std::span<std::optional<Hit>> hits) const {
  LR_CHECK(rays.size() == hits.size() && rays.size() <= kCoherentBatchMax);
  VisibilityContext context = make_context(Visibility::CameraRay, RTC_INTERSECT_CONTEXT_FLAG_COHERENT);
  RTCRayHit rh[kCoherentBatchMax];
  for (size_t i = 0; i < rays.size(); ++i) set_ray_hit(rays[i], rh[i]);
  rtcIntersect1M(m_impl->top, &context.embree, rh, unsigned(rays.size()), sizeof(RTCRayHit));
  for (size_t i = 0; i < rays.size(); ++i) hits[i] = hit_of(rh[i]);
}

bool Accel::occluded(const Ray3f& ray, Visibility visibility) const {
  VisibilityContext context = make_context(visibility);
  RTCRay r;
  set_ray(ray, r);
  rtcOccluded1(m_impl->top, &context.embree, &r);
  return is_blocked(r);
}

void Accel::intersect_each(std::span<const Ray3f> rays, std::span<std::optional<Hit>> hits) const {
  LR_CHECK(rays.size() == hits.size() && rays.size() <= kCoherentBatchMax);
  VisibilityContext context = make_context(Visibility::Scene);
  RTCRayHit rh[kCoherentBatchMax];
  for (size_t i = 0; i < rays.size(); ++i) set_ray_hit(rays[i], rh[i]);
  rtcIntersect1M(m_impl->top, &context.embree, rh, unsigned(rays.size()), sizeof(RTCRayHit));
  for (size_t i = 0; i < rays.size(); ++i) hits[i] = hit_of(rh[i]);
}

void Accel::occluded_each(std::span<const Ray3f> rays, std::span<bool> blocked) const {
  LR_CHECK(rays.size() == blocked.size() && rays.size() <= kCoherentBatchMax);
  VisibilityContext context = make_context(Visibility::Scene);
  RTCRay r[kCoherentBatchMax];
  for (size_t i = 0; i < rays.size(); ++i) set_ray(rays[i], r[i]);
  rtcOccluded1M(m_impl->top, &context.embree, r, unsigned(rays.size()), sizeof(RTCRay));
  for (size_t i = 0; i < rays.size(); ++i) blocked[i] = is_blocked(r[i]);
}

bool Accel::camera_sees(const SurfaceInteraction& si, Vec3f toward_camera) const {
  if (si.material < 0) return true;  // the default material is double-sided
  const Material& m = m_impl->scene->materials[size_t(si.material)];
  if (m.double_sided || m.is_glass()) return true;
  // geometric_normal faces the ray that found si; front_face says whether that is the front.
  const float side = dot(toward_camera, si.geometric_normal);
  return si.front_face ? side > 0 : side < 0;
}

SurfaceInteraction Accel::interaction(const Ray3f& ray, const Hit& hit) const {
  const Impl::InstanceData& d = m_impl->instances[hit.instance];
  const uint32_t* tri = &d.indices[size_t(hit.triangle) * 3];
  // The corners in three values of their own, not an array: GCC kept an array on the stack,
  // stored each corner in 8 + 4 bytes and read them back in 8-byte loads across those
  // stores, a failed store-to-load forwarding on every hit (docs/performance.md).
  const auto corner = [&](uint32_t index) -> Vec3f {
    const Vec3f o = load_vertex(d.vertices, index);
    if (d.baked) return o;
    const float* m = d.world_from_object;
    return {m[0] * o.x + m[1] * o.y + m[2] * o.z + m[3], m[4] * o.x + m[5] * o.y + m[6] * o.z + m[7],
            m[8] * o.x + m[9] * o.y + m[10] * o.z + m[11]};
  };
  const Vec3f p0 = corner(tri[0]), p1 = corner(tri[1]), p2 = corner(tri[2]);
  const float u = hit.barycentric.x, v = hit.barycentric.y, w = 1 - u - v;

  SurfaceInteraction si;
  // From the barycentrics of world-space vertices: o + t d carries the error of t times |d|,
  // which grows with distance; this stays within a few ulps of the triangle's plane.
  si.position = p0 * w + p1 * u + p2 * v;
  Vec3f ng;
  if (d.face_normals && !std::isnan(d.face_normals[hit.triangle].x)) {
    ng = d.face_normals[hit.triangle];
  } else {
    ng = cross(p1 - p0, p2 - p0);
    const float ng_len = length(ng);
    ng = ng_len > 0 ? ng / ng_len : normalize(-ray.direction);
  }
  const bool toward_ray = dot(ng, ray.direction) < 0;
  si.front_face = toward_ray != d.mirrored;
  // Both normals from registers (the shading one copied from the stored geometric one was
  // an 8-byte load across two 4-byte stores: a failed store-to-load forwarding).
  const Vec3f facing = toward_ray ? ng : -ng;
  si.geometric_normal = facing;
  si.shading_normal = facing;
  if (const Vec3f* normals = d.normals) {
    Vec3f n = normals[tri[0]] * w + normals[tri[1]] * u + normals[tri[2]] * v;
    if (!d.world_normals) {
      const float* nm = d.normal_matrix;
      n = {nm[0] * n.x + nm[1] * n.y + nm[2] * n.z, nm[3] * n.x + nm[4] * n.y + nm[5] * n.z,
           nm[6] * n.x + nm[7] * n.y + nm[8] * n.z};
    }
    const float len = length(n);
    if (len > 0 && std::isfinite(len)) {
      n = n / len;
      si.shading_normal = dot(n, facing) < 0 ? -n : n;
    }
  }
  for (int s = 0; s < 2; ++s)
    if (const Vec2f* tc = d.texcoords[s]) si.uv[s] = tc[tri[0]] * w + tc[tri[1]] * u + tc[tri[2]] * v;
  if (const Rgb* colors = d.colors) si.vertex_color = colors[tri[0]] * w + colors[tri[1]] * u + colors[tri[2]] * v;
  si.material = d.material;
  si.mesh = d.mesh_index;
  si.triangle = hit.triangle;
  si.instance = hit.instance;
  return si;
}

// The face normals of baked instance i, from interaction() (face_normals still null): the
// same instructions as a hit's, so the same bits. A triangle's normal is kept where two hits
// agree on it, one with IEEE denormals and one with them flushed (the render threads flush
// them, other callers of interaction() do not) and from two different ray directions (a
// degenerate triangle's normal is the ray's); elsewhere NaN, computed per hit.
void Accel::precompute_face_normals(size_t i) {
  Impl::InstanceData& d = m_impl->instances[i];
  const Mesh& mesh = m_impl->scene->meshes[size_t(d.mesh_index)];
  const size_t n = mesh.indices.size() / 3;
  std::vector<Vec3f>& normals = m_impl->face_normals[i];
  normals.assign(n, Vec3f{});
  std::vector<Vec3f> flushed(n);
  // The unflipped normal: interaction() turns it toward the ray, and front_face says whether
  // it did (toward_ray = front_face != mirrored).
  auto normal_of = [&](uint32_t triangle, Vec3f direction) {
    const SurfaceInteraction si = interaction(Ray3f{{0, 0, 0}, direction}, Hit{1, uint32_t(i), triangle, {0, 0}});
    return si.front_face != d.mirrored ? si.geometric_normal : -si.geometric_normal;
  };
  {
    const FlushDenormalsScope ieee(false);
    for (size_t t = 0; t < n; ++t) normals[t] = normal_of(uint32_t(t), {0, 0, 1});
  }
  {
    const FlushDenormalsScope flush(true);
    for (size_t t = 0; t < n; ++t) flushed[t] = normal_of(uint32_t(t), {0, 1, 0});
  }
  constexpr float nan = std::numeric_limits<float>::quiet_NaN();
  for (size_t t = 0; t < n; ++t) {
    const Vec3f a = normals[t], b = flushed[t];
    const bool same = std::bit_cast<uint32_t>(a.x) == std::bit_cast<uint32_t>(b.x) &&
                      std::bit_cast<uint32_t>(a.y) == std::bit_cast<uint32_t>(b.y) &&
                      std::bit_cast<uint32_t>(a.z) == std::bit_cast<uint32_t>(b.z);
    if (!same || !std::isfinite(a.x) || !std::isfinite(a.y) || !std::isfinite(a.z)) normals[t] = {nan, nan, nan};
  }
  d.face_normals = normals.data();
}

const Scene& Accel::scene() const { return *m_impl->scene; }
Vec3f Accel::bounds_min() const { return m_impl->lower; }
Vec3f Accel::bounds_max() const { return m_impl->upper; }

}  // namespace lr
