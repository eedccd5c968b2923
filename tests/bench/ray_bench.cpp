// Embree-only ray rate (issue 22): the ceiling the whole render's ray rate is compared with.
// `ray_bench SCENE [rays] [threads...]` loads SCENE through lensrender's own loader, builds
// a plain Embree scene of it (one triangle geometry per placed mesh, baked to world space,
// RTC_SCENE_FLAG_ROBUST and RTC_BUILD_QUALITY_MEDIUM as lr::Accel builds them) and traces
// the rays of a diffuse bounce: origins uniform by area over the triangles, offset off the
// front face as the renderer offsets them, directions cosine-distributed about the front
// normal, with rtcIntersect1; and the shadow rays of next-event estimation: from the same
// points to points uniform by area on the emissive triangles (other surface points when the
// scene has none), stopped 1e-4 short, with rtcOccluded1. Each on 1 and 2 threads (or the
// counts given) in a oneTBB arena of that many threads, every thread its own
// rtcInitIntersectContext (incoherent, as the renderer's incoherent rays).
//
// Prints one JSON object: per thread count, M rays/s by wall clock and per CPU-second
// (process user + system time: on a shared machine the per-CPU-second figure is what one
// thread traces while it holds a core), best of 5 runs; the same rays through lr::Accel
// (intersect / occluded) and through its wavefront's streams (intersect_each / occluded_each,
// 64 rays a call), the renderer's entry points, on one thread; and "mixed", one
// intersection and one occlusion per vertex as the path tracer spends them:
// 2 / (1/rate_intersect + 1/rate_occluded).
#include <embree3/rtcore.h>
#include <sys/resource.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/rng.h"
#include "core/sampling.h"
#include "scene/accel.h"
#include "scene/load_scene.h"

namespace {

using namespace lr;

struct Triangle {
  Vec3f p0, p1, p2;
  bool emissive = false;
};

std::vector<Triangle> world_triangles(const Scene& scene) {
  std::vector<Triangle> out;
  for (const MeshInstance& inst : scene.instances) {
    const Mesh& mesh = scene.meshes[inst.mesh];
    const bool emissive = mesh.material >= 0 && scene.materials[mesh.material].is_emissive();
    auto world = [&](uint32_t i) {
      const Vec3d p = inst.world_from_object.apply_point(Vec3d{mesh.positions[i].x, mesh.positions[i].y, mesh.positions[i].z});
      return Vec3f{float(p.x), float(p.y), float(p.z)};
    };
    for (size_t t = 0; t + 2 < mesh.indices.size(); t += 3)
      out.push_back({world(mesh.indices[t]), world(mesh.indices[t + 1]), world(mesh.indices[t + 2]), emissive});
  }
  return out;
}

// Picks triangles with probability proportional to their area (inverse CDF on a prefix sum).
class AreaSampler {
 public:
  AreaSampler(const std::vector<Triangle>& tris, bool emissive_only) : m_tris(tris) {
    double sum = 0;
    for (size_t i = 0; i < tris.size(); ++i) {
      if (emissive_only && !tris[i].emissive) continue;
      sum += 0.5 * length(cross(tris[i].p1 - tris[i].p0, tris[i].p2 - tris[i].p0));
      m_cdf.push_back(sum);
      m_index.push_back(uint32_t(i));
    }
  }
  bool empty() const { return m_cdf.empty() || m_cdf.back() <= 0; }
  // A point uniform by area and its triangle's unit front normal.
  std::pair<Vec3f, Vec3f> sample(Pcg32& rng) const {
    const double u = rng.next_double() * m_cdf.back();
    const size_t k = std::min(size_t(std::upper_bound(m_cdf.begin(), m_cdf.end(), u) - m_cdf.begin()), m_cdf.size() - 1);
    const Triangle& t = m_tris[m_index[k]];
    float a = rng.next_float(), b = rng.next_float();
    if (a + b > 1) a = 1 - a, b = 1 - b;
    return {t.p0 + (t.p1 - t.p0) * a + (t.p2 - t.p0) * b, normalize(cross(t.p1 - t.p0, t.p2 - t.p0))};
  }

 private:
  const std::vector<Triangle>& m_tris;
  std::vector<double> m_cdf;
  std::vector<uint32_t> m_index;
};

struct RaySets {
  std::vector<Ray3f> bounce, shadow;
};

RaySets make_rays(const std::vector<Triangle>& tris, size_t n, uint64_t seed) {
  const AreaSampler surfaces(tris, false), lights(tris, true);
  if (surfaces.empty()) throw std::runtime_error("the scene has no triangles of non-zero area");
  Pcg32 rng(seed);
  RaySets rays;
  for (size_t i = 0; i < n; ++i) {
    const auto [p, normal] = surfaces.sample(rng);
    const Vec3f origin = offset_ray_origin(p, normal, normal);
    const Vec3f wi = Framef::from_normal(normal).to_world(cosine_sample_hemisphere({rng.next_float(), rng.next_float()}));
    rays.bounce.push_back({origin, wi});
    const Vec3f target = (lights.empty() ? surfaces : lights).sample(rng).first;
    const float distance = length(target - origin);
    rays.shadow.push_back({origin, (target - origin) * (1.0f / distance), 0.0f, distance * (1.0f - 1e-4f)});
  }
  return rays;
}

// Plain Embree: the scene as lr::Accel builds it for a scene without alpha masks or instancing.
struct EmbreeScene {
  RTCDevice device = rtcNewDevice(nullptr);
  RTCScene scene = rtcNewScene(device);
  explicit EmbreeScene(const std::vector<Triangle>& tris) {
    rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);
    rtcSetSceneBuildQuality(scene, RTC_BUILD_QUALITY_MEDIUM);
    RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v = static_cast<float*>(
        rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), 3 * tris.size()));
    auto* idx = static_cast<uint32_t*>(
        rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(uint32_t), tris.size()));
    for (size_t t = 0; t < tris.size(); ++t) {
      const Vec3f p[3] = {tris[t].p0, tris[t].p1, tris[t].p2};
      for (int k = 0; k < 3; ++k) {
        v[9 * t + 3 * k] = p[k].x, v[9 * t + 3 * k + 1] = p[k].y, v[9 * t + 3 * k + 2] = p[k].z;
        idx[3 * t + k] = uint32_t(3 * t + k);
      }
    }
    rtcSetGeometryBuildQuality(g, RTC_BUILD_QUALITY_MEDIUM);
    rtcCommitGeometry(g);
    rtcAttachGeometry(scene, g);
    rtcReleaseGeometry(g);
    rtcCommitScene(scene);
  }
  ~EmbreeScene() {
    rtcReleaseScene(scene);
    rtcReleaseDevice(device);
  }
};

RTCRay to_rtc(const Ray3f& r) {
  RTCRay out{};
  out.org_x = r.origin.x, out.org_y = r.origin.y, out.org_z = r.origin.z;
  out.dir_x = r.direction.x, out.dir_y = r.direction.y, out.dir_z = r.direction.z;
  out.tnear = r.t_min, out.tfar = r.t_max, out.mask = ~0u, out.flags = 0;
  return out;
}

double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

struct Rate {
  double wall = 0, per_cpu = 0;  // M rays/s
};

// Best of `repeat` runs of trace(begin, end) over n rays in an arena of `threads` threads.
template <class Trace>
Rate measure(size_t n, int threads, int repeat, Trace trace) {
  Rate best;
  tbb::task_arena arena(threads);
  for (int r = 0; r < repeat; ++r) {
    const double cpu0 = cpu_seconds();
    const auto t0 = std::chrono::steady_clock::now();
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 4096), [&](const tbb::blocked_range<size_t>& range) {
        trace(range.begin(), range.end());
      });
    });
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double cpu = cpu_seconds() - cpu0;
    best.wall = std::max(best.wall, 1e-6 * double(n) / wall);
    if (cpu > 0) best.per_cpu = std::max(best.per_cpu, 1e-6 * double(n) / cpu);
  }
  return best;
}

std::string json_rate(const Rate& r) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "{\"mrays_per_s\": %.4g, \"mrays_per_cpu_s\": %.4g}", r.wall, r.per_cpu);
  return buf;
}

double mixed(double intersect, double occluded) { return 2.0 / (1.0 / intersect + 1.0 / occluded); }

}  // namespace

int main(int argc, char** argv) try {
  if (argc < 2) {
    std::fprintf(stderr, "usage: ray_bench SCENE [rays (1000000)] [threads... (1 2)]\n");
    return 2;
  }
  const size_t n = argc > 2 ? std::stoul(argv[2]) : 1000000;
  std::vector<int> thread_counts;
  for (int i = 3; i < argc; ++i) thread_counts.push_back(std::stoi(argv[i]));
  if (thread_counts.empty()) thread_counts = {1, 2};
  constexpr int kRepeat = 5;

  const Scene scene = load_scene(argv[1]);
  const std::vector<Triangle> tris = world_triangles(scene);
  const RaySets rays = make_rays(tris, n, 22);
  const EmbreeScene embree(tris);

  std::vector<uint8_t> hit(n), blocked(n);
  auto intersect = [&](size_t begin, size_t end) {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    for (size_t i = begin; i < end; ++i) {
      RTCRayHit rh{};
      rh.ray = to_rtc(rays.bounce[i]);
      rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
      rtcIntersect1(embree.scene, &context, &rh);
      hit[i] = rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
    }
  };
  auto occluded = [&](size_t begin, size_t end) {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    for (size_t i = begin; i < end; ++i) {
      RTCRay r = to_rtc(rays.shadow[i]);
      rtcOccluded1(embree.scene, &context, &r);
      blocked[i] = r.tfar < 0;  // Embree sets tfar to -inf on a hit
    }
  };

  std::string json = "{\n  \"triangles\": " + std::to_string(tris.size()) +
                     ",\n  \"rays\": " + std::to_string(n) + ",\n  \"threads\": {\n";
  for (size_t k = 0; k < thread_counts.size(); ++k) {
    const int t = thread_counts[k];
    const Rate ri = measure(n, t, kRepeat, intersect), ro = measure(n, t, kRepeat, occluded);
    json += "    \"" + std::to_string(t) + "\": {\"intersect\": " + json_rate(ri) + ", \"occluded\": " + json_rate(ro) +
            ", \"mixed\": " + json_rate({mixed(ri.wall, ro.wall), mixed(ri.per_cpu, ro.per_cpu)}) + "}" +
            (k + 1 < thread_counts.size() ? ",\n" : "\n");
  }
  // The renderer's entry points on the same rays (Embree plus lensrender's hit conversion).
  const Accel accel(scene);
  const Rate ai = measure(n, 1, kRepeat, [&](size_t begin, size_t end) {
    for (size_t i = begin; i < end; ++i) hit[i] = accel.intersect(rays.bounce[i]).has_value();
  });
  const Rate ao = measure(n, 1, kRepeat, [&](size_t begin, size_t end) {
    for (size_t i = begin; i < end; ++i) blocked[i] = accel.occluded(rays.shadow[i]);
  });
  // The path tracer's wavefront entry points (one incoherent ray stream per batch of a chunk's
  // kCoherentBatchMax paths), on the same rays.
  const Rate si = measure(n, 1, kRepeat, [&](size_t begin, size_t end) {
    std::optional<Hit> batch_hits[Accel::kCoherentBatchMax];
    for (size_t i = begin; i < end; i += Accel::kCoherentBatchMax) {
      const size_t m = std::min(Accel::kCoherentBatchMax, end - i);
      accel.intersect_each(std::span(rays.bounce.data() + i, m), std::span(batch_hits, m));
      for (size_t k = 0; k < m; ++k) hit[i + k] = batch_hits[k].has_value();
    }
  });
  const Rate so = measure(n, 1, kRepeat, [&](size_t begin, size_t end) {
    bool batch_blocked[Accel::kCoherentBatchMax];
    for (size_t i = begin; i < end; i += Accel::kCoherentBatchMax) {
      const size_t m = std::min(Accel::kCoherentBatchMax, end - i);
      accel.occluded_each(std::span(rays.shadow.data() + i, m), std::span(batch_blocked, m));
      for (size_t k = 0; k < m; ++k) blocked[i + k] = batch_blocked[k];
    }
  });
  size_t hits = 0, blocks = 0;
  for (size_t i = 0; i < n; ++i) hits += hit[i], blocks += blocked[i];
  char tail[256];
  std::snprintf(tail, sizeof tail, "  },\n  \"accel_1_thread\": {\"intersect\": %s, \"occluded\": %s},\n", json_rate(ai).c_str(),
                json_rate(ao).c_str());
  json += tail;
  std::snprintf(tail, sizeof tail, "  \"accel_streams_1_thread\": {\"intersect\": %s, \"occluded\": %s},\n",
                json_rate(si).c_str(), json_rate(so).c_str());
  json += tail;
  std::snprintf(tail, sizeof tail, "  \"hit_fraction\": %.4f,\n  \"occluded_fraction\": %.4f\n}\n", double(hits) / double(n),
                double(blocks) / double(n));
  json += tail;
  std::fputs(json.c_str(), stdout);
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "ray_bench: %s\n", e.what());
  return 1;
}
