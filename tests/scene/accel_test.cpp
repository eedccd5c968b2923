// Embree accelerator against independent computations: Möller-Trumbore in double precision,
// instance placement, alpha masking and self-intersection after offset_ray_origin.
#include "scene/accel.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <random>

#include "core/denormals.h"
#include "core/rng.h"

namespace lr {
namespace {

Mesh make_quad(const std::string& name, float half, float z, int material = -1) {
  Mesh m;
  m.name = name;
  m.positions = {{-half, -half, z}, {half, -half, z}, {half, half, z}, {-half, half, z}};
  m.texcoords[0] = {{0, 1}, {1, 1}, {1, 0}, {0, 0}};
  m.indices = {0, 1, 2, 0, 2, 3};
  m.material = material;
  return m;
}

// UV sphere of radius r around c: every triangle's vertices lie on the sphere.
Mesh make_sphere(Vec3f c, float r, int n_theta, int n_phi) {
  Mesh m;
  m.name = "sphere";
  for (int i = 0; i <= n_theta; ++i) {
    const double th = std::numbers::pi * i / n_theta;
    for (int j = 0; j < n_phi; ++j) {
      const double ph = 2 * std::numbers::pi * j / n_phi;
      m.positions.push_back(c + Vec3f{float(r * std::sin(th) * std::cos(ph)), float(r * std::cos(th)),
                                      float(r * std::sin(th) * std::sin(ph))});
    }
  }
  for (int i = 0; i < n_theta; ++i)
    for (int j = 0; j < n_phi; ++j) {
      const uint32_t a = uint32_t(i * n_phi + j), b = uint32_t(i * n_phi + (j + 1) % n_phi);
      const uint32_t c2 = a + uint32_t(n_phi), d = b + uint32_t(n_phi);
      if (i != 0) m.indices.insert(m.indices.end(), {a, b, d});
      if (i != n_theta - 1) m.indices.insert(m.indices.end(), {a, d, c2});
    }
  return m;
}

struct MtHit {
  double t, u, v;
};
// Möller-Trumbore in double precision, independent of Embree.
std::optional<MtHit> moller_trumbore(Vec3d o, Vec3d d, Vec3d p0, Vec3d p1, Vec3d p2) {
  const Vec3d e1 = p1 - p0, e2 = p2 - p0, pv = cross(d, e2);
  const double det = dot(e1, pv);
  if (std::fabs(det) < 1e-300) return std::nullopt;
  const Vec3d tv = o - p0;
  const double u = dot(tv, pv) / det;
  const Vec3d qv = cross(tv, e1);
  const double v = dot(d, qv) / det;
  const double t = dot(e2, qv) / det;
  if (u < 0 || v < 0 || u + v > 1 || t <= 0) return std::nullopt;
  return MtHit{t, u, v};
}

Scene single_mesh_scene(Mesh mesh) {
  Scene s;
  s.meshes.push_back(std::move(mesh));
  s.instances.push_back({0, Mat4::identity()});
  return s;
}

TEST(Accel, MatchesMollerTrumboreOnRandomTriangles) {
  std::mt19937 rng(1234);
  std::uniform_real_distribution<float> U(-1, 1);
  int compared = 0, misses = 0;
  for (int trial = 0; trial < 200; ++trial) {
    Mesh m;
    m.name = "tri";
    m.positions = {{U(rng), U(rng), U(rng) - 3}, {U(rng), U(rng), U(rng) - 3}, {U(rng), U(rng), U(rng) - 3}};
    m.indices = {0, 1, 2};
    Scene s = single_mesh_scene(m);
    Accel accel(s);
    for (int k = 0; k < 20; ++k) {
      const Vec3f o{U(rng) * 0.2f, U(rng) * 0.2f, 0.5f};
      const Vec3f target{U(rng), U(rng), -3};
      const Vec3f d = target - o;
      const auto ref = moller_trumbore(vec_cast<double>(o), vec_cast<double>(d), vec_cast<double>(m.positions[0]),
                                       vec_cast<double>(m.positions[1]), vec_cast<double>(m.positions[2]));
      const auto hit = accel.intersect({o, d});
      // Rays within float noise of an edge may legitimately disagree; skip those.
      if (ref && std::min({ref->u, ref->v, 1 - ref->u - ref->v}) < 1e-4) continue;
      ASSERT_EQ(bool(ref), bool(hit)) << "trial " << trial << " ray " << k;
      if (!ref) {
        ++misses;
        continue;
      }
      EXPECT_NEAR(hit->t, ref->t, 1e-5 * ref->t);
      EXPECT_NEAR(hit->barycentric.x, ref->u, 1e-4);
      EXPECT_NEAR(hit->barycentric.y, ref->v, 1e-4);
      EXPECT_TRUE(accel.occluded({o, d}));
      EXPECT_FALSE(accel.occluded({o, d, 0, float(ref->t * 0.99)}));
      const SurfaceInteraction si = accel.interaction({o, d}, *hit);
      const Vec3d p_ref = vec_cast<double>(o) + vec_cast<double>(d) * ref->t;
      EXPECT_NEAR(si.position.x, p_ref.x, 1e-5);
      EXPECT_NEAR(si.position.y, p_ref.y, 1e-5);
      EXPECT_NEAR(si.position.z, p_ref.z, 1e-5);
      EXPECT_LT(dot(si.geometric_normal, d), 0) << "normal must face the incoming ray";
      ++compared;
    }
  }
  EXPECT_GT(compared, 200);
  EXPECT_GT(misses, 200);
}

TEST(Accel, CoherentBatchFindsTheSameHitsAsSingleRays) {
  // A sphere over a quad; 64-ray batches fanned from one point (camera-like) and scattered
  // ones, some missing everything, some with a short t_max: each hit equal to intersect()'s
  // (same triangle, t and barycentrics to float rounding), and misses where it misses.
  Scene s;
  s.meshes = {make_sphere({0, 0, -3}, 1, 24, 48), make_quad("floor", 5, -4.5f)};
  s.instances = {{0, Mat4::identity()}, {1, Mat4::identity()}};
  Accel accel(s);
  std::mt19937 rng(99);
  std::uniform_real_distribution<float> U(-1, 1);
  int hits = 0, misses = 0;
  for (int batch = 0; batch < 40; ++batch) {
    const size_t n = batch % 5 == 0 ? 37 : Accel::kCoherentBatchMax;
    std::vector<Ray3f> rays(n);
    for (Ray3f& r : rays) {
      const bool scattered = batch % 2 == 1;
      r.origin = scattered ? Vec3f{U(rng) * 3, U(rng) * 3, 1 + U(rng)} : Vec3f{0.01f * U(rng), 0.01f * U(rng), 1};
      r.direction = normalize(Vec3f{U(rng) * 0.8f, U(rng) * 0.8f, -1});
      if (batch % 3 == 2) r.t_max = 3.5f;
    }
    std::vector<std::optional<Hit>> batch_hits(n);
    accel.intersect_coherent(rays, batch_hits);
    for (size_t i = 0; i < n; ++i) {
      const std::optional<Hit> single = accel.intersect(rays[i]);
      ASSERT_EQ(bool(single), bool(batch_hits[i])) << "batch " << batch << " ray " << i;
      if (!single) {
        ++misses;
        continue;
      }
      ++hits;
      EXPECT_EQ(single->instance, batch_hits[i]->instance);
      EXPECT_EQ(single->triangle, batch_hits[i]->triangle);
      EXPECT_NEAR(single->t, batch_hits[i]->t, 1e-6f * single->t);
      EXPECT_NEAR(single->barycentric.x, batch_hits[i]->barycentric.x, 1e-5f);
      EXPECT_NEAR(single->barycentric.y, batch_hits[i]->barycentric.y, 1e-5f);
    }
  }
  EXPECT_GT(hits, 500);
  EXPECT_GT(misses, 100);
}

TEST(Accel, IncoherentBatchesFindTheSameHitsAndOcclusionsAsSingleRays) {
  // The path tracer's continuation and shadow rays go through intersect_each / occluded_each;
  // its images stay bit-identical only if every hit is intersect()'s to the bit. Rays from
  // scattered points in scattered directions (some missing, some with a short t_max), in
  // batches of every size the wavefront leaves.
  Scene s;
  s.meshes = {make_sphere({0, 0, -3}, 1, 24, 48), make_quad("floor", 5, -4.5f)};
  s.instances = {{0, Mat4::identity()}, {1, Mat4::identity()}};
  Accel accel(s);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> U(-1, 1);
  int hits = 0, misses = 0, blocked = 0;
  for (size_t n = 0; n <= Accel::kCoherentBatchMax; ++n) {
    std::vector<Ray3f> rays(n);
    for (Ray3f& r : rays) {
      r.origin = {U(rng) * 3, U(rng) * 3, U(rng) * 2};
      r.direction = normalize(Vec3f{U(rng), U(rng), U(rng) - 0.5f});
      if (rng() % 3 == 0) r.t_max = 2 + U(rng);
    }
    std::vector<std::optional<Hit>> batch_hits(n);
    bool batch_blocked[Accel::kCoherentBatchMax];
    accel.intersect_each(rays, batch_hits);
    accel.occluded_each(rays, std::span(batch_blocked, n));
    for (size_t i = 0; i < n; ++i) {
      const std::optional<Hit> single = accel.intersect(rays[i]);
      ASSERT_EQ(bool(single), bool(batch_hits[i])) << "batch of " << n << ", ray " << i;
      EXPECT_EQ(accel.occluded(rays[i]), batch_blocked[i]) << "batch of " << n << ", ray " << i;
      blocked += batch_blocked[i];
      if (!single) {
        ++misses;
        continue;
      }
      ++hits;
      EXPECT_EQ(single->instance, batch_hits[i]->instance);
      EXPECT_EQ(single->triangle, batch_hits[i]->triangle);
      EXPECT_EQ(single->t, batch_hits[i]->t);
      EXPECT_EQ(single->barycentric.x, batch_hits[i]->barycentric.x);
      EXPECT_EQ(single->barycentric.y, batch_hits[i]->barycentric.y);
    }
  }
  EXPECT_GT(hits, 300);
  EXPECT_GT(misses, 300);
  EXPECT_GT(blocked, 300);
}

TEST(Accel, EmptySceneHitsNothing) {
  Scene s;
  Accel accel(s);
  EXPECT_FALSE(accel.intersect({{0, 0, 0}, {0, 0, -1}}));
  EXPECT_FALSE(accel.occluded({{0, 0, 0}, {0, 0, -1}}));
}

TEST(Accel, NormalsFaceTheRayAndFrontFaceFollowsWinding) {
  Mesh q = make_quad("q", 1, 0);  // counter-clockwise seen from +z: front normal +z
  q.normals.assign(4, Vec3f{0, 0, 1});
  Scene s = single_mesh_scene(q);
  Accel accel(s);
  const Ray3f from_front{{0.1f, 0.2f, 2}, {0, 0, -1}};
  auto h = accel.intersect(from_front);
  ASSERT_TRUE(h);
  auto si = accel.interaction(from_front, *h);
  EXPECT_TRUE(si.front_face);
  EXPECT_NEAR(si.geometric_normal.z, 1, 1e-6);
  EXPECT_NEAR(si.shading_normal.z, 1, 1e-6);
  EXPECT_NEAR(si.uv[0].x, 0.55f, 1e-5);  // u = (x + 1) / 2
  EXPECT_NEAR(si.uv[0].y, 0.4f, 1e-5);   // v = (1 - y) / 2
  const Ray3f from_back{{0.1f, 0.2f, -2}, {0, 0, 1}};
  h = accel.intersect(from_back);
  ASSERT_TRUE(h);
  si = accel.interaction(from_back, *h);
  EXPECT_FALSE(si.front_face);
  EXPECT_NEAR(si.geometric_normal.z, -1, 1e-6);
  EXPECT_NEAR(si.shading_normal.z, -1, 1e-6);
}

// Baked meshes' face normals are precomputed (issue 22); a hit's geometric normal must stay
// the unit normal of its winding (against double precision), mirrored placements included,
// and a degenerate triangle keeps the per-hit answer (the normal toward the ray), with
// denormals flushed or not.
TEST(Accel, PrecomputedFaceNormalsAreTheWindingsUnitNormals) {
  Mesh m;
  m.name = "tris";
  Pcg32 rng(5);
  for (int t = 0; t < 200; ++t)
    for (int k = 0; k < 3; ++k)
      m.positions.push_back({float(rng.next_double() * 4 - 2), float(rng.next_double() * 4 - 2), float(rng.next_double() * 4 - 2)});
  m.positions.insert(m.positions.end(), {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}});  // degenerate: collinear
  for (uint32_t i = 0; i < uint32_t(m.positions.size()); ++i) m.indices.push_back(i);
  for (const double sx : {1.0, -1.0}) {
    Scene s = single_mesh_scene(m);
    s.instances[0].world_from_object.m[0][0] = sx;  // -1: a mirroring placement
    Accel accel(s);
    for (const bool flush : {false, true}) {
      const FlushDenormalsScope mode(flush);
      for (uint32_t t = 0; t < 201; ++t) {
        const Vec3f dir = normalize(Vec3f{0.3f, -0.5f, 0.8f});
        const SurfaceInteraction si = accel.interaction(Ray3f{{0, 0, 0}, dir}, Hit{1, 0, t, {0.25f, 0.25f}});
        if (t == 200) {
          EXPECT_NEAR(dot(si.geometric_normal, -dir), 1.0f, 1e-6f);
          continue;
        }
        Vec3d p[3];
        for (int k = 0; k < 3; ++k) {
          p[k] = vec_cast<double>(m.positions[3 * t + uint32_t(k)]);
          p[k].x *= sx;
        }
        // The world-space winding's normal, turned toward the ray; a mirroring placement
        // reverses which side the winding calls front.
        const Vec3d n = normalize(cross(p[1] - p[0], p[2] - p[0]));
        const bool toward_ray = dot(n, vec_cast<double>(dir)) < 0;
        EXPECT_EQ(si.front_face, toward_ray != (sx < 0)) << t;
        const Vec3d expected = toward_ray ? n : -n;
        EXPECT_NEAR(si.geometric_normal.x, expected.x, 1e-5) << t;
        EXPECT_NEAR(si.geometric_normal.y, expected.y, 1e-5) << t;
        EXPECT_NEAR(si.geometric_normal.z, expected.z, 1e-5) << t;
      }
    }
  }
}

// Both ways of placing a mesh twice: Embree instances (forced) and baked copies.
class AccelPlacement : public ::testing::TestWithParam<uint64_t> {};

TEST_P(AccelPlacement, TwoInstancesOfOneMeshAreBothHit) {
  Scene s;
  s.meshes.push_back(make_quad("q", 0.5f, 0));
  s.meshes[0].normals.assign(4, Vec3f{0, 0, 1});
  // Left copy translated; right copy rotated 90 degrees about +y (normal -> +x... facing +x) and translated.
  s.instances.push_back({0, Mat4::translate({-2, 0, -5})});
  const double h = std::sqrt(0.5);
  s.instances.push_back({0, Mat4::translate({2, 0, -5}) * Mat4::rotate_quaternion(0, h, 0, h)});
  Accel accel(s, AccelOptions{.bake_max_extra_triangles = GetParam()});

  const Ray3f left{{-2.1f, 0.2f, 0}, {0, 0, -1}};
  auto hl = accel.intersect(left);
  ASSERT_TRUE(hl);
  EXPECT_EQ(hl->instance, 0u);
  EXPECT_NEAR(hl->t, 5, 1e-5);
  auto si = accel.interaction(left, *hl);
  EXPECT_NEAR(si.position.x, -2.1f, 1e-5);
  EXPECT_NEAR(si.position.z, -5, 1e-5);
  EXPECT_EQ(si.mesh, 0);

  // The rotated copy is a quad in the plane x = 2 spanning z in [-5.5, -4.5]; its normal is +x.
  const Ray3f right{{10, 0.1f, -5.2f}, {-1, 0, 0}};
  auto hr = accel.intersect(right);
  ASSERT_TRUE(hr);
  EXPECT_EQ(hr->instance, 1u);
  EXPECT_NEAR(hr->t, 8, 1e-5);
  si = accel.interaction(right, *hr);
  EXPECT_NEAR(si.position.x, 2, 1e-5);
  EXPECT_NEAR(si.position.y, 0.1f, 1e-5);
  EXPECT_NEAR(si.position.z, -5.2f, 1e-5);
  EXPECT_NEAR(si.shading_normal.x, 1, 1e-5);
  EXPECT_TRUE(si.front_face);
  // Between the copies there is nothing.
  EXPECT_FALSE(accel.intersect({{0, 0, 0}, {0, 0, -1}}));
  EXPECT_NEAR(accel.bounds_min().x, -2.5f, 1e-5);
  EXPECT_NEAR(accel.bounds_max().x, 2, 1e-5);
}
INSTANTIATE_TEST_SUITE_P(InstancedAndBaked, AccelPlacement, ::testing::Values(uint64_t(0), uint64_t(1000)));

// doubleSided false: camera rays skip back faces, rays toward the camera the same faces
// (which they meet from the front), every other ray meets both; the front is the
// counter-clockwise side in object space, which a mirroring placement keeps (glTF: the
// determinant flips the winding order that means front), for baked and instanced meshes
// alike. Glass is seen from both sides by every ray (a path inside must leave).
TEST(Accel, SingleSidedMaterialsHideTheirBackFacesFromTheCameraUnderAnyPlacement) {
  for (const bool instanced : {false, true})
    for (const bool mirrored : {false, true})
      for (const bool glass : {false, true}) {
        Scene scene;
        Material m;
        m.double_sided = false;
        if (glass) m.transmission = 1;
        scene.materials.push_back(m);
        scene.meshes.push_back(make_quad("q", 0.5f, 0.0f, 0));  // counter-clockwise seen from +z
        const Mat4 place = mirrored ? Mat4::scale({-1, 1, 1}) : Mat4::identity();
        scene.instances.push_back({0, place});
        scene.instances.push_back({0, Mat4::translate({10, 0, 0}) * place});
        AccelOptions options;
        options.bake_max_extra_triangles = instanced ? 0 : 1000;
        const Accel accel(scene, options);
        const std::string what = std::string(instanced ? "instanced" : "baked") + (mirrored ? " mirrored" : "") +
                                 (glass ? " glass" : "");
        for (const float x : {0.1f, 10.1f}) {
          const Ray3f from_front{{x, 0.2f, 1}, {0, 0, -1}}, from_back{{x, 0.2f, -1}, {0, 0, 1}};
          // Scene rays: both sides, with the side they met.
          const auto front_hit = accel.intersect(from_front), back_hit = accel.intersect(from_back);
          ASSERT_TRUE(front_hit.has_value() && back_hit.has_value()) << what;
          const SurfaceInteraction front = accel.interaction(from_front, *front_hit);
          const SurfaceInteraction back = accel.interaction(from_back, *back_hit);
          EXPECT_TRUE(front.front_face) << what;
          EXPECT_FALSE(back.front_face) << what;
          EXPECT_TRUE(accel.occluded(from_front)) << what;
          EXPECT_TRUE(accel.occluded(from_back)) << what;
          // Camera rays: the front only, unless glass; rays toward the camera the reverse.
          EXPECT_TRUE(accel.intersect(from_front, Visibility::CameraRay).has_value()) << what;
          EXPECT_TRUE(accel.occluded(from_front, Visibility::CameraRay)) << what;
          EXPECT_EQ(accel.intersect(from_back, Visibility::CameraRay).has_value(), glass) << what;
          EXPECT_EQ(accel.occluded(from_back, Visibility::CameraRay), glass) << what;
          EXPECT_TRUE(accel.occluded(from_back, Visibility::TowardCamera)) << what;
          EXPECT_EQ(accel.occluded(from_front, Visibility::TowardCamera), glass) << what;
          // The point as a join sees it: the camera on the front side sees it, from behind
          // only on glass, whichever side the interaction was found from.
          for (const SurfaceInteraction& si : {front, back}) {
            EXPECT_TRUE(accel.camera_sees(si, {0, 0, 1})) << what;
            EXPECT_EQ(accel.camera_sees(si, {0, 0, -1}), glass) << what;
          }
        }
      }
}

TEST(Accel, AlphaMaskSkipsTransparentTexels) {
  Scene s;
  Texture tex;
  tex.path = "mask";
  tex.width = 2;
  tex.height = 1;
  tex.channels = 4;
  tex.texels = {1, 1, 1, 0.1f, 1, 1, 1, 0.9f};  // left half transparent, right half opaque
  tex.nearest = true;
  tex.wrap_s = tex.wrap_t = WrapMode::ClampToEdge;
  s.textures.push_back(tex);
  Material masked;
  masked.alpha_mode = AlphaMode::Mask;
  masked.alpha_cutoff = 0.5f;
  masked.base_color_texture.texture = 0;
  s.materials.push_back(masked);
  s.meshes.push_back(make_quad("masked", 1, 0, 0));
  s.meshes.push_back(make_quad("backstop", 1, -1));
  s.instances.push_back({0, Mat4::identity()});
  s.instances.push_back({1, Mat4::identity()});
  Accel accel(s);

  const Ray3f through_left{{-0.5f, 0, 1}, {0, 0, -1}};
  auto h = accel.intersect(through_left);
  ASSERT_TRUE(h);
  EXPECT_EQ(h->instance, 1u) << "transparent texel must be skipped";
  EXPECT_NEAR(h->t, 2, 1e-5);
  EXPECT_FALSE(accel.occluded({{-0.5f, 0, 1}, {0, 0, -1}, 0, 1.5f}));

  const Ray3f on_right{{0.5f, 0, 1}, {0, 0, -1}};
  h = accel.intersect(on_right);
  ASSERT_TRUE(h);
  EXPECT_EQ(h->instance, 0u);
  EXPECT_NEAR(h->t, 1, 1e-5);
  EXPECT_TRUE(accel.occluded({{0.5f, 0, 1}, {0, 0, -1}, 0, 1.5f}));

  // The same through a coherent batch (Embree calls the filter with packets of rays): rays
  // across both halves, each hitting what a single ray finds.
  std::vector<Ray3f> rays;
  for (int i = 0; i < 64; ++i) rays.push_back({{-0.95f + 1.9f * float(i) / 63.0f, 0.3f * float(i % 7) / 7.0f, 1}, {0, 0, -1}});
  std::vector<std::optional<Hit>> hits(rays.size());
  accel.intersect_coherent(rays, hits);
  int skipped = 0;
  for (size_t i = 0; i < rays.size(); ++i) {
    ASSERT_TRUE(hits[i]);
    EXPECT_EQ(hits[i]->instance, rays[i].origin.x < 0 ? 1u : 0u) << "ray " << i;
    skipped += hits[i]->instance == 1u;
  }
  EXPECT_EQ(skipped, 32);
  // And through incoherent batches (the path tracer's continuation and shadow rays).
  std::fill(hits.begin(), hits.end(), std::nullopt);
  accel.intersect_each(rays, hits);
  bool blocked[Accel::kCoherentBatchMax];
  for (Ray3f& r : rays) r.t_max = 1.5f;
  accel.occluded_each(rays, std::span(blocked, rays.size()));
  for (size_t i = 0; i < rays.size(); ++i) {
    ASSERT_TRUE(hits[i]);
    EXPECT_EQ(hits[i]->instance, rays[i].origin.x < 0 ? 1u : 0u) << "ray " << i;
    EXPECT_EQ(blocked[i], rays[i].origin.x >= 0) << "ray " << i;
  }
}

TEST(Accel, AlphaBlendIsStochasticAndConsistent) {
  Scene s;
  Material half;
  half.alpha_mode = AlphaMode::Blend;
  half.base_alpha = 0.3f;  // no texture: the factor alone
  s.materials.push_back(half);
  s.meshes.push_back(make_quad("blend", 1, 0, 0));
  s.instances.push_back({0, Mat4::identity()});
  Accel accel(s);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> U(-0.99f, 0.99f);
  int hits = 0, disagreements = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const Ray3f r{{U(rng), U(rng), 1}, {0, 0, -1}};
    const bool hit = bool(accel.intersect(r));
    hits += hit;
    disagreements += hit != accel.occluded(r);
  }
  EXPECT_EQ(disagreements, 0) << "camera and shadow rays through one point must agree";
  // Binomial(20000, 0.3): sigma = 65 hits; allow 5 sigma.
  EXPECT_NEAR(double(hits), 0.3 * n, 5 * std::sqrt(n * 0.3 * 0.7));
}

TEST(Accel, OffsetOriginsNeverReHitTheirOwnTriangle) {
  // A large, far-from-origin sphere makes float spacing coarse: the worst case for acne.
  const Vec3f centre{3000, -200, 1500};
  const float radius = 800;
  Scene s = single_mesh_scene(make_sphere(centre, radius, 96, 192));
  Accel accel(s);
  const Mesh& mesh = s.meshes[0];
  const size_t n_tri = mesh.indices.size() / 3;
  std::mt19937 rng(42);
  std::uniform_real_distribution<float> U(0, 1);
  int self_hits = 0, self_hits_without_offset = 0, escaped_outward = 0, outward = 0, inward_hits = 0, inward = 0;
  const int n_rays = 100000;
  for (int i = 0; i < n_rays; ++i) {
    const uint32_t tri = uint32_t(std::min(size_t(U(rng) * float(n_tri)), n_tri - 1));
    float b1 = U(rng), b2 = U(rng);
    if (b1 + b2 > 1) { b1 = 1 - b1; b2 = 1 - b2; }
    // A camera ray onto the chosen point gives the hit we leave from.
    const Vec3f p0 = mesh.positions[mesh.indices[3 * tri]], p1 = mesh.positions[mesh.indices[3 * tri + 1]],
                p2 = mesh.positions[mesh.indices[3 * tri + 2]];
    const Vec3f target = p0 * (1 - b1 - b2) + p1 * b1 + p2 * b2;
    const Vec3f eye = centre + normalize(target - centre) * (radius * 3);
    const Ray3f camera{eye, target - eye};
    const auto h = accel.intersect(camera);
    if (!h) continue;
    const SurfaceInteraction si = accel.interaction(camera, *h);
    // Random direction on either side of the surface.
    const float z = 2 * U(rng) - 1, phi = 2 * std::numbers::pi_v<float> * U(rng), r = std::sqrt(1 - z * z);
    Vec3f d{r * std::cos(phi), r * std::sin(phi), z};
    if (std::fabs(dot(d, si.geometric_normal)) < 1e-3f) continue;
    const Ray3f next{offset_ray_origin(si.position, si.geometric_normal, d), d};
    const auto h2 = accel.intersect(next);
    const bool out = dot(d, si.geometric_normal) > 0;  // geometric normal faces the camera: outward
    if (out) {
      ++outward;
      if (!h2) ++escaped_outward;
    } else {
      ++inward;
      if (h2) ++inward_hits;
    }
    if (h2 && h2->triangle == h->triangle && h2->t < 1e-2f * radius) ++self_hits;
    const auto h3 = accel.intersect({si.position, d});
    if (h3 && h3->triangle == h->triangle && h3->t < 1e-2f * radius) ++self_hits_without_offset;
  }
  // The setup is sensitive: leaving from the unoffset hit point re-hits the own triangle
  // for a large share of rays (about half, here).
  EXPECT_GT(self_hits_without_offset, n_rays / 10);
  EXPECT_EQ(self_hits, 0);
  EXPECT_EQ(escaped_outward, outward) << "rays leaving a convex mesh outward hit nothing";
  EXPECT_EQ(inward_hits, inward) << "rays into the sphere hit its far side";
  EXPECT_GT(outward + inward, n_rays * 9 / 10);
}

TEST(Accel, OffsetRayOriginMovesToTheDirectionSide) {
  const Vec3f p{1.5f, -2.0f, 1e-3f};
  const Vec3f n{0, 0, 1};
  EXPECT_GT(offset_ray_origin(p, n, {0, 0, 1}).z, p.z);
  EXPECT_LT(offset_ray_origin(p, n, {0, 0, -1}).z, p.z);
  const Vec3f far{1e5f, 1e5f, 1e5f};
  const Vec3f o = offset_ray_origin(far, normalize(Vec3f{1, 1, 1}), {1, 0, 0});
  EXPECT_GT(o.x, far.x);
  EXPECT_LT(o.x - far.x, 2e-5f * far.x);  // a few hundred ulps (1 ulp = 6e-8 relative), not a visible gap
}

}  // namespace
}  // namespace lr
