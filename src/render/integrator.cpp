#include "render/integrator.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "camera/camera_importance.h"
#include "core/error.h"
#include "core/sampling.h"
#include "render/manifold_joins.h"

namespace lr {

namespace {

// Shadow rays stop this fraction short of the light's point, so they do not hit the emitter.
constexpr float kShadowRayShortening = 1e-4f;
// Russian roulette starts at this path vertex (1 = first hit after the camera).
constexpr int kRouletteFromVertex = 3;

bool is_black(Rgb c) { return c.x <= 0 && c.y <= 0 && c.z <= 0; }

// The origin of a ray that crosses the surface (a transmission): out of line, so that the
// reflection path keeps offset_ray_origin inlined.
[[gnu::noinline]] Vec3f far_side_origin(const SurfaceInteraction& si, Vec3f direction) {
  return offset_ray_origin(si.position, si.geometric_normal, direction);
}

// Beer-Lambert transmittance exp(-sigma_a d) over a distance d (d may be infinite; a zero
// coefficient transmits everything).
Rgb transmittance(Rgb sigma_a, float d) {
  Rgb t;
  for (int c = 0; c < 3; ++c) t[c] = sigma_a[c] > 0 ? std::exp(-sigma_a[c] * d) : 1.0f;
  return t;
}

// One path between two of its vertices: the locals of the bounce loop, so that the paths of a
// wavefront can take turns.
struct PathState {
  Rgb radiance{0, 0, 0};
  Rgb beta{1, 1, 1};
  Ray3f ray;  // the ray whose hit comes next
  // The previous scattering vertex, for the MIS weight of emitters found by BSDF sampling.
  // After a delta lobe (and for the camera ray) light sampling could not have found what
  // the ray hits: it counts in full.
  bool prev_delta = true;
  float prev_bsdf_pdf = 0;
  Vec3f prev_position, prev_normal;
  // Product of eta^2 over the refractions so far: beta * eta_scale is the path's energy
  // throughput, which Russian roulette should see (radiance scales by 1/eta^2 inside glass).
  float eta_scale = 1;
  // Absorption coefficient of the medium the ray travels in (inside volumetric glass), 1/m.
  Rgb sigma_a{0, 0, 0};
  bool in_medium = false;
  // Beside light tracing: whether the first vertex scattered by a delta lobe (then every
  // path through it is this tracer's).
  bool first_bounce_delta = false;
  // This vertex's light sample while its shadow ray is out: it adds nee_product * nee_scale
  // (split there so that the sum is the one-path loop's expression, contracted alike).
  Rgb nee_product;
  float nee_scale = 0;
  bool continues = false;  // `ray` leaves this vertex
};

// Beside light tracing with joins: what a camera path's vertices so far were, for the joins'
// strategies (integrator.h): its camera ray, the last two vertices, the run of delta vertices
// that ends at the latest, and the caustic joins' z, the latest vertex with a non-delta
// lobe sampled, on a path whose first vertex scattered by a delta lobe.
struct JoinHistory {
  const CameraRayMade* made = nullptr;  // the path's camera ray
  int delta_run = 0;                    // the delta vertices just before the current one
  // The latest vertices, as many as a chain has (the last index the latest): position,
  // geometric normal, placement.
  static constexpr int kKept = ManifoldJoins::kMaxChainVertices;
  Vec3f positions[kKept], normals[kKept];
  uint32_t instances[kKept] = {};
  int z_vertex = 0;  // 0: none
  SurfaceInteraction z;
  bool z_in_medium = false;  // the segment arriving at z is inside glass
  Vec3f z_w_camera;          // unit, from z toward the camera's side
  double z_pdf = 0;          // z's BSDF density of the direction it sent the path on
};

// The camera path's share of a path that hits area light point `si` (emitting le toward the
// path) at vertex `vertex` right after delta vertices, against the manifold joins that make
// the same path (bdpt.cpp's s = 0 weights): the highlights join where every vertex before was
// a delta one (camera -> chain -> light), the caustic join where they follow z.
double camera_share_against_joins(const PathTracer& tr, const JoinHistory& h, const SurfaceInteraction& si, Rgb le,
                                  int vertex) {
  const int k = h.delta_run;
  if (k < 1 || k > JoinHistory::kKept) return 1.0;
  const int before_chain = vertex - k - 1;
  if (before_chain != 0 && before_chain != h.z_vertex) return 1.0;
  const size_t first = size_t(JoinHistory::kKept - k);
  const std::span<const Vec3f> x(h.positions + first, size_t(k)), normals(h.normals + first, size_t(k));
  const std::span<const uint32_t> instances(h.instances + first, size_t(k));
  const std::optional<ManifoldJoins::Chain> kind = ManifoldJoins::chain_of(x, normals, instances, si.position);
  if (!kind) return 1.0;
  std::optional<LightOrigin> y = tr.lights.origin_at_hit(si.instance, si.triangle, si.position);
  if (!y) return 1.0;
  // The joins check the emission toward the chain: the light point carries its radiance.
  y->radiance = le;
  if (before_chain == 0)
    return tr.manifold->camera_weight(h.made->camera_point, *kind, instances, x, *y, h.made->wavelength_nm);
  // (Two reflections on two objects, and the chains reflected inside glass, are highlights
  // chains only.)
  if (*kind != ManifoldJoins::Chain::Reflection && *kind != ManifoldJoins::Chain::Refraction) return 1.0;
  return 1.0 - tr.manifold->caustic_share(h.z, h.z_in_medium, h.z_w_camera, h.z_pdf, *y, instances[0], *kind, x);
}

// The camera path's share of the lamp seen directly (area light point `si`, the camera ray's
// hit) against the light side's join of the lamp's point to the camera (bdpt's s = 0 against
// s = 1, t = 1): the power heuristic on the two densities per unit area of the lamp, the
// camera's (CameraImportance::pdf_direction_of_sample, to area by cos θ_y / r^2) and the
// light's.
double camera_share_against_lamp_join(const PathTracer& tr, const CameraRayMade& made, const SurfaceInteraction& si) {
  const std::optional<LightOrigin> y = tr.lights.origin_at_hit(si.instance, si.triangle, si.position);
  if (!y || !(y->pdf > 0)) return 1.0;
  const Vec3f d = si.position - made.camera_point;
  const double r2 = double(length_squared(d));
  if (!(r2 > 0)) return 1.0;
  const double pdf_sa = tr.lamp_join_camera->pdf_direction_of_sample(*made.sample, *made.ray, made.camera_point,
                                                                     si.position, made.wavelength_nm);
  const double p_camera = pdf_sa * std::abs(double(dot(y->normal, d))) / (std::sqrt(r2) * r2);
  if (!std::isfinite(p_camera)) return 1.0;
  const double p_light = double(y->pdf);
  return p_camera * p_camera / (p_camera * p_camera + p_light * p_light);
}

// The path tracer for scenes with glass (kGlass) or without: without, no path refracts, and
// the constant folds away the media, the far-side origins and the eta^2 bookkeeping, which
// cost a scene without glass about 1% of its render time per vertex.
// kBesideLightTracing: the camera's share of --integrator light (see integrator.h); the
// constant folds the share's tests away from the plain path tracer.
//
// A path vertex's sampler dimensions (Sampler::get_2d_pairs): (light selection, BSDF lobe),
// the light's point, the BSDF's direction and, from kRouletteFromVertex on, the roulette's
// number (the first coordinate of a fourth pair: get_1d()'s value; a path that does not reach
// the roulette ends there, so the dimensions it skips are nobody's).
// With the draws come what depends on them alone: the light sample's choice (LightSet::choose:
// the light and the point on it) and the diffuse lobe's direction for the BSDF sample.
struct VertexDraws {
  std::array<Vec2f, 4> u;
  LightChoice light;
  Vec3f cosine_direction;  // cosine_sample_hemisphere(u[2])
};
// Two paths' at a time (Sampler::get_2d_pairs_of_two: their dimensions side by side in one
// vector), the last one alone.
void draw_vertex_dimensions(std::span<Sampler* const> samplers, std::span<const uint8_t> paths, int vertex,
                            VertexDraws* draws) {
  const bool roulette = vertex >= kRouletteFromVertex;
  size_t j = 0;
  for (; j + 1 < paths.size(); j += 2) {
    Sampler& a = *samplers[paths[j]];
    Sampler& b = *samplers[paths[j + 1]];
    if (roulette)
      Sampler::get_2d_pairs_of_two<4>(a, b, &draws[j].u, &draws[j + 1].u);
    else
      Sampler::get_2d_pairs_of_two<3>(a, b, &draws[j].u, &draws[j + 1].u);
  }
  if (j < paths.size()) {
    Sampler& last = *samplers[paths[j]];
    if (roulette)
      draws[j].u = last.get_2d_pairs<4>();
    else
      std::copy_n(last.get_2d_pairs<3>().begin(), 3, draws[j].u.begin());
  }
}

// One vertex of path p: the hit of p.ray (nullopt: it left the scene) at path vertex `vertex`,
// with the vertex's draws (unset beyond tr.max_depth).
// Adds what the hit emits, draws the vertex's light sample and BSDF sample, and leaves the
// continuation in p.ray (p.continues). Returns whether the light sample waits on *shadow:
// if that ray is not blocked, p.radiance += p.nee_product * p.nee_scale.
// history: beside light tracing with joins (the lamp join, the manifold joins), the path's
// JoinHistory; else null.
template <bool kGlass, bool kBesideLightTracing>
bool scatter_at_vertex(const PathTracer& tr, PathState& p, const std::optional<Hit>& hit, int vertex,
                       const VertexDraws& draws, Ray3f* shadow, JoinHistory* history) {
  const bool use_nee = tr.transport != LightTransport::BsdfSamplingOnly;
  const bool use_bsdf_hits = tr.transport != LightTransport::LightSamplingOnly;
  p.continues = false;
  if (!hit) {
    // Beside light tracing, the environment found after a delta bounce, behind a first
    // vertex that was not one, ends a caustic path: the light tracer's.
    const bool env_caustic = kBesideLightTracing && vertex >= 2 && p.prev_delta && !p.first_bounce_delta;
    if (tr.lights.has_environment() && (p.prev_delta || use_bsdf_hits) && !env_caustic) {
      const Rgb le = tr.lights.eval_environment(p.ray.direction);
      float w = 1;
      if (!p.prev_delta && use_nee)
        w = power_heuristic(p.prev_bsdf_pdf, tr.lights.pdf_environment(p.prev_normal, p.ray.direction));
      p.radiance += p.beta * le * w;
    }
    return false;
  }
  const bool scatters = vertex < tr.max_depth, roulette = vertex >= kRouletteFromVertex;
  if (kGlass && p.in_medium) p.beta *= transmittance(p.sigma_a, hit->t);  // ray.direction is unit: t in metres
  const SurfaceInteraction si = tr.accel.interaction(p.ray, *hit);
  const Vec3f wo = -p.ray.direction;

  // Beside light tracing, an emitter found after a delta bounce, behind a first vertex
  // that was not one, ends a caustic path: the light tracer's.
  const bool caustic = kBesideLightTracing && vertex >= 2 && p.prev_delta && !p.first_bounce_delta;
  if (tr.materials.is_emissive(si.material) && (p.prev_delta || use_bsdf_hits) && !caustic) {
    const Rgb le = tr.lights.emitted_at_hit(si.instance, si.triangle, si.uv, wo);
    if (!is_black(le)) {
      float w = 1;
      if (!p.prev_delta && use_nee)
        w = power_heuristic(p.prev_bsdf_pdf,
                            tr.lights.pdf_emitter_hit(si.instance, si.triangle, p.prev_position, si.position));
      if constexpr (kBesideLightTracing)
        if (history) {
          if (vertex == 1 && tr.lamp_join_camera) w *= float(camera_share_against_lamp_join(tr, *history->made, si));
          if (tr.manifold && p.prev_delta) w *= float(camera_share_against_joins(tr, *history, si, le, vertex));
        }
      p.radiance += p.beta * le * w;
    }
  }
  if (!scatters) return false;

  const Framef frame = Framef::from_normal(si.shading_normal);
  const Vec3f wo_local = frame.to_local(wo);
  const Bsdf* constant_bsdf = tr.materials.constant_bsdf_at(si);
  const BsdfAtWo bsdf =
      constant_bsdf ? prepare_bsdf(*constant_bsdf, wo_local) : prepare_bsdf(tr.materials.bsdf_at(si), wo_local);
  const Vec2f u_choice = draws.u[0], u_light = draws.u[1], u_bsdf = draws.u[2];
  // Rays that leave this vertex to the side the geometric normal faces (reflections)
  // share one offset origin; transmissions start on the other side.
  const Vec3f origin = offset_ray_origin(si.position, si.geometric_normal, si.geometric_normal);
  // The medium beyond the surface, for rays that cross it: a volumetric glass is entered
  // through its front face and left through its back face; anything else changes nothing.
  auto medium_beyond = [&](Rgb* sigma) {
    if (!tr.materials.is_volume_boundary(si.material)) {
      *sigma = p.sigma_a;
      return p.in_medium;
    }
    *sigma = si.front_face ? tr.materials.absorption(si.material) : Rgb{0, 0, 0};
    return si.front_face;
  };

  // Next-event estimation: one light sample, weighted against BSDF sampling. Not at a
  // vertex whose lobes are all deltas: no light sample can lie on them.
  const bool do_nee = use_nee && !bsdf.all_delta();
  const LightSample ls =
      do_nee ? tr.lights.sample_chosen(draws.light, si.position, frame, u_choice.x, u_light) : LightSample{};
  // The continuation's BSDF sample, drawn next to the light sample: it does not depend on
  // it, and the two chains of divisions and square roots overlap in the CPU instead of each
  // waiting on its own (the same values either way).
  const std::optional<BsdfSample> bs = sample_bsdf(bsdf, u_choice.y, u_bsdf, draws.cosine_direction);
  bool waits_on_shadow = false;
  if (do_nee) {
    const float cos_g = dot(ls.wi, si.geometric_normal);
    const bool through = kGlass && cos_g < 0 && bsdf.p_glass > 0;  // through rough glass
    if (ls.pdf > 0 && !is_black(ls.li) && (cos_g > 0 || through)) {
      const Vec3f wi_local = frame.to_local(ls.wi);
      const BsdfEval e = eval_bsdf(bsdf, wi_local);
      if (!is_black(e.f)) {
        *shadow = Ray3f{through ? far_side_origin(si, ls.wi) : origin, ls.wi, 0.0f,
                        std::isfinite(ls.distance) ? ls.distance * (1.0f - kShadowRayShortening) : 3.0e38f};
        waits_on_shadow = true;
        const float w = (ls.delta || !use_bsdf_hits) ? 1.0f : power_heuristic(ls.pdf, e.pdf);
        // (One expression for both cases: the same arithmetic as without media.)
        Rgb li = ls.li;
        if (kGlass && (p.in_medium || through)) [[unlikely]] {
          Rgb sigma = p.sigma_a;
          if (!through || medium_beyond(&sigma)) li *= transmittance(sigma, ls.distance);
        }
        p.nee_product = p.beta * e.f * li;
        p.nee_scale = std::abs(wi_local.z) * w / ls.pdf;
      }
    }
  }

  // Caustic joins from every vertex of a path whose first vertex scattered by a delta lobe,
  // through a specular chain to a light point drawn by the light sample's numbers (bdpt.cpp's,
  // which draws it from the s = 1 strategy's; u_choice.y, the lobe's number, picks the chain:
  // the join's estimate is unbiased for any prefix, whatever the continuation draws). The
  // light tracer never makes such a path (its camera join needs a first vertex that is not a
  // delta one), so the camera's hit of the light is the only other strategy, at any depth:
  // the caustic that a diffuse surface seen in the mirror or through the glass receives
  // from light bounced off a wall first (camera -> glass -> glass -> floor -> wall -> mirror
  // -> lamp) is this join's at the wall. (bdpt joins only where every vertex before z was a
  // delta one: deeper, its connections make the path too, bdpt.cpp.)
  const bool camera_owns_path = kBesideLightTracing && history && tr.manifold && vertex >= 2 && p.first_bounce_delta;
  if constexpr (kBesideLightTracing)
    if (camera_owns_path && !p.in_medium && vertex + 1 < tr.max_depth && !bsdf.all_delta() &&
        !tr.lights.picks_distant(u_choice.x))
      if (const std::optional<LightOrigin> o = tr.lights.sample_origin(u_choice.x, u_light))
        p.radiance +=
            tr.manifold->join_caustics(si, wo, frame, bsdf, p.beta, *o, tr.max_depth - vertex - 1, u_choice.y);

  // Continue the path with the BSDF sample.
  if (!bs) return waits_on_shadow;
  const Vec3f wi = normalize(frame.to_world(bs->wi));
  // The true surface must agree with the shading frame on the side wi leaves to: no light
  // leaks through an opaque surface, none is reflected from inside glass.
  const float cos_g = dot(wi, si.geometric_normal);
  if ((kGlass && bs->transmitted) ? cos_g >= 0 : cos_g <= 0) return waits_on_shadow;
  if constexpr (kBesideLightTracing)
    if (history) {
      JoinHistory& h = *history;
      constexpr int last = JoinHistory::kKept - 1;
      std::copy(h.positions + 1, h.positions + JoinHistory::kKept, h.positions);
      std::copy(h.normals + 1, h.normals + JoinHistory::kKept, h.normals);
      std::copy(h.instances + 1, h.instances + JoinHistory::kKept, h.instances);
      h.positions[last] = si.position;
      h.normals[last] = si.geometric_normal;
      h.instances[last] = si.instance;
      h.delta_run = bs->delta ? h.delta_run + 1 : 0;
      if (!bs->delta) {
        h.z_vertex = camera_owns_path ? vertex : 0;
        if (camera_owns_path) {
          h.z = si;
          h.z_in_medium = p.in_medium;
          h.z_w_camera = wo;
          h.z_pdf = eval_bsdf(bsdf, bs->wi).pdf;
        }
      }
    }
  p.beta *= bs->weight;
  if (kBesideLightTracing && vertex == 1) p.first_bounce_delta = bs->delta;
  if (kGlass) p.eta_scale *= bs->eta_scale;
  p.prev_delta = bs->delta;
  p.prev_bsdf_pdf = bs->pdf;
  p.prev_position = si.position;
  p.prev_normal = si.shading_normal;
  if (kGlass && bs->transmitted) [[unlikely]]
    p.in_medium = medium_beyond(&p.sigma_a);

  // Russian roulette (unbiased: survivors are divided by the survival probability).
  if (roulette) {
    const float u_roulette = draws.u[3].x;
    const float survive = std::min(1.0f, max_component(p.beta) * p.eta_scale);
    if (!(u_roulette < survive)) return waits_on_shadow;
    p.beta /= survive;
  }
  p.ray = Ray3f{(kGlass && bs->transmitted) ? far_side_origin(si, wi) : origin, wi};
  p.continues = true;
  return waits_on_shadow;
}

// The paths of a wavefront advance one vertex at a time, all together: every live path
// scatters at its hit, then their shadow rays are traced, then their continuations, each set
// as one Embree stream (x0.87 the render time of one Embree call per ray; interleaving the
// paths alone gained nothing: docs/performance.md). Each path's arithmetic and sampler draws
// are those of a path traced alone.
static_assert(kPathWavefrontMax <= 256 &&
              kPathWavefrontMax <= Accel::kCoherentBatchMax);  // uint8_t indices; one stream
struct NoJoinHistories {};
template <bool kGlass, bool kBesideLightTracing>
void trace_paths_in(const PathTracer& tr, std::span<const Ray3f> camera_rays,
                    std::span<const std::optional<Hit>> first_hits, std::span<Sampler* const> samplers,
                    std::span<const CameraRayMade> made, std::span<Rgb> radiance, uint64_t* scene_rays) {
  const size_t n = camera_rays.size();
  LR_CHECK(n <= kPathWavefrontMax && first_hits.size() == n && samplers.size() == n && radiance.size() == n);
  std::array<PathState, kPathWavefrontMax> paths;
  // Beside light tracing, the joins' bookkeeping (none for the plain path tracer).
  std::conditional_t<kBesideLightTracing, std::array<JoinHistory, kPathWavefrontMax>, NoJoinHistories> histories;
  const bool with_joins = kBesideLightTracing && (tr.manifold || tr.lamp_join_camera);
  if constexpr (kBesideLightTracing) {
    LR_CHECK(!with_joins || made.size() == n);
    if (with_joins)
      for (size_t i = 0; i < n; ++i) histories[i].made = &made[i];
  }
  // The live paths (indices into paths), their hits in the same order, and the rays out.
  std::array<uint8_t, kPathWavefrontMax> live;
  std::array<std::optional<Hit>, kPathWavefrontMax> hits;
  std::array<Ray3f, kPathWavefrontMax> rays;
  std::array<uint8_t, kPathWavefrontMax> waiting;  // the paths whose shadow rays are in `rays`
  std::array<bool, kPathWavefrontMax> blocked;
  std::array<VertexDraws, kPathWavefrontMax> draws;  // the live paths' draws, in `live` order
  std::array<Vec2f, kPathWavefrontMax> u_bsdf;       // their draws' u[2], side by side for the lanes
  std::array<Vec3f, kPathWavefrontMax> cosine_directions;
  for (size_t i = 0; i < n; ++i) {
    paths[i].ray = camera_rays[i];
    hits[i] = first_hits[i];
    live[i] = uint8_t(i);
  }
  size_t live_count = n;
  uint64_t rays_traced = 0;
  const auto history_of = [&](size_t i) -> JoinHistory* {
    if constexpr (kBesideLightTracing)
      return with_joins ? &histories[i] : nullptr;
    else
      return nullptr;
  };
  for (int vertex = 1; live_count > 0; ++vertex) {
    rays_traced += live_count;  // the rays that found these hits (or missed)
    // The live paths' sampler draws first, in a loop of their own: they depend on nothing of
    // the hits, and the paths' chains of multiplications run side by side (inside each
    // path's vertex they were a chain that the rest waited on). Then, in a loop of their own
    // for the same reason, what depends on the draws alone: the light sample's choice and
    // the diffuse direction, eight paths at a time in vector lanes (inside the vertex their
    // chains of compares, loads, a division and a square root lengthened the one from the hit).
    if (vertex < tr.max_depth) {
      draw_vertex_dimensions(samplers, std::span(live.data(), live_count), vertex, draws.data());
      if (tr.transport != LightTransport::BsdfSamplingOnly)
        for (size_t j = 0; j < live_count; ++j) draws[j].light = tr.lights.choose(draws[j].u[0].x, draws[j].u[1]);
      for (size_t j = 0; j < live_count; ++j) u_bsdf[j] = draws[j].u[2];
      cosine_sample_hemispheres(std::span(u_bsdf.data(), live_count), std::span(cosine_directions.data(), live_count));
      for (size_t j = 0; j < live_count; ++j) draws[j].cosine_direction = cosine_directions[j];
    }
    size_t shadow_count = 0;
    for (size_t j = 0; j < live_count; ++j)
      if (scatter_at_vertex<kGlass, kBesideLightTracing>(tr, paths[live[j]], hits[j], vertex, draws[j],
                                                         &rays[shadow_count], history_of(live[j])))
        waiting[shadow_count++] = live[j];
    tr.accel.occluded_each(std::span(rays.data(), shadow_count), std::span(blocked.data(), shadow_count));
    rays_traced += shadow_count;
    for (size_t k = 0; k < shadow_count; ++k) {
      PathState& p = paths[waiting[k]];
      if (!blocked[k]) p.radiance += p.nee_product * p.nee_scale;
    }
    size_t next = 0;
    for (size_t j = 0; j < live_count; ++j)
      if (paths[live[j]].continues) {
        rays[next] = paths[live[j]].ray;
        live[next++] = live[j];
      }
    live_count = next;
    tr.accel.intersect_each(std::span(rays.data(), live_count), std::span(hits.data(), live_count));
  }
  for (size_t i = 0; i < n; ++i) radiance[i] = paths[i].radiance;
  *scene_rays += rays_traced;
}

}  // namespace

void trace_paths(const PathTracer& tr, std::span<const Ray3f> camera_rays,
                 std::span<const std::optional<Hit>> first_hits, std::span<Sampler* const> samplers,
                 std::span<Rgb> radiance, uint64_t* scene_rays) {
  if (tr.materials.has_glass())
    trace_paths_in<true, false>(tr, camera_rays, first_hits, samplers, {}, radiance, scene_rays);
  else
    trace_paths_in<false, false>(tr, camera_rays, first_hits, samplers, {}, radiance, scene_rays);
}

void trace_paths_beside_light_tracing(const PathTracer& tr, std::span<const Ray3f> camera_rays,
                                      std::span<const std::optional<Hit>> first_hits,
                                      std::span<Sampler* const> samplers, std::span<const CameraRayMade> made,
                                      std::span<Rgb> radiance, uint64_t* scene_rays) {
  if (tr.materials.has_glass())
    trace_paths_in<true, true>(tr, camera_rays, first_hits, samplers, made, radiance, scene_rays);
  else
    trace_paths_in<false, true>(tr, camera_rays, first_hits, samplers, made, radiance, scene_rays);
}

}  // namespace lr
