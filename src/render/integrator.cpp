#include "render/integrator.h"

#include <algorithm>
#include <cmath>

#include "core/sampling.h"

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

// The path tracer for scenes with glass (kGlass) or without: without, no path refracts, and
// the constant folds away the media, the far-side origins and the eta^2 bookkeeping, which
// cost a scene without glass about 1% of its render time per vertex.
// kBesideLightTracing: the camera's share of --integrator light (see integrator.h); the
// constant folds the share's tests away from the plain path tracer.
template <bool kGlass, bool kBesideLightTracing>
Rgb trace_path_in(const PathTracer& tr, const Ray3f& camera_ray, const std::optional<Hit>& first_hit, Sampler& sampler,
                  uint64_t* scene_rays) {
  const bool use_nee = tr.transport != LightTransport::BsdfSamplingOnly;
  const bool use_bsdf_hits = tr.transport != LightTransport::LightSamplingOnly;
  Rgb radiance{0, 0, 0};
  Rgb beta{1, 1, 1};
  Ray3f ray = camera_ray;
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
  uint64_t rays = 0;
  // Beside light tracing: whether the first vertex scattered by a delta lobe (then every
  // path through it is this tracer's).
  bool first_bounce_delta = false;

  for (int vertex = 1;; ++vertex) {
    ++rays;
    const std::optional<Hit> hit = vertex == 1 ? first_hit : tr.accel.intersect(ray);
    if (!hit) {
      // Beside light tracing, the environment found after a delta bounce, behind a first
      // vertex that was not one, ends a caustic path: the light tracer's.
      const bool env_caustic = kBesideLightTracing && vertex >= 2 && prev_delta && !first_bounce_delta;
      if (tr.lights.has_environment() && (prev_delta || use_bsdf_hits) && !env_caustic) {
        const Rgb le = tr.lights.eval_environment(ray.direction);
        float w = 1;
        if (!prev_delta && use_nee) w = power_heuristic(prev_bsdf_pdf, tr.lights.pdf_environment(prev_normal, ray.direction));
        radiance += beta * le * w;
      }
      break;
    }
    if (kGlass && in_medium) beta *= transmittance(sigma_a, hit->t);  // ray.direction is unit: t in metres
    const SurfaceInteraction si = tr.accel.interaction(ray, *hit);
    const Vec3f wo = -ray.direction;

    // Beside light tracing, an emitter found after a delta bounce, behind a first vertex
    // that was not one, ends a caustic path: the light tracer's.
    const bool caustic = kBesideLightTracing && vertex >= 2 && prev_delta && !first_bounce_delta;
    if (tr.materials.is_emissive(si.material) && (prev_delta || use_bsdf_hits) && !caustic) {
      const Rgb le = tr.lights.emitted_at_hit(si.instance, si.triangle, si.uv, wo);
      if (!is_black(le)) {
        float w = 1;
        if (!prev_delta && use_nee)
          w = power_heuristic(prev_bsdf_pdf, tr.lights.pdf_emitter_hit(si.instance, si.triangle, prev_position, si.position));
        radiance += beta * le * w;
      }
    }
    if (vertex >= tr.max_depth) break;

    const Framef frame = Framef::from_normal(si.shading_normal);
    const BsdfAtWo bsdf = prepare_bsdf(tr.materials.bsdf_at(si), frame.to_local(wo));
    const Vec2f u_choice = sampler.get_2d();  // (light selection, BSDF lobe)
    const Vec2f u_light = sampler.get_2d();
    const Vec2f u_bsdf = sampler.get_2d();
    // Rays that leave this vertex to the side the geometric normal faces (reflections)
    // share one offset origin; transmissions start on the other side.
    const Vec3f origin = offset_ray_origin(si.position, si.geometric_normal, si.geometric_normal);
    // The medium beyond the surface, for rays that cross it: a volumetric glass is entered
    // through its front face and left through its back face; anything else changes nothing.
    auto medium_beyond = [&](Rgb* sigma) {
      if (!tr.materials.is_volume_boundary(si.material)) {
        *sigma = sigma_a;
        return in_medium;
      }
      *sigma = si.front_face ? tr.materials.absorption(si.material) : Rgb{0, 0, 0};
      return si.front_face;
    };

    // Next-event estimation: one light sample, weighted against BSDF sampling. Not at a
    // vertex whose lobes are all deltas: no light sample can lie on them.
    const bool do_nee = use_nee && !bsdf.all_delta();
    const LightSample ls = do_nee ? tr.lights.sample_in_frame(si.position, frame, u_choice.x, u_light) : LightSample{};
    // The continuation's BSDF sample, drawn before the shadow ray is traced: it does not
    // depend on it, and next to the light sample the two chains of divisions and square roots
    // overlap in the CPU instead of each waiting on its own (the same values either way).
    const std::optional<BsdfSample> bs = sample_bsdf(bsdf, u_choice.y, u_bsdf);
    if (do_nee) {
      const float cos_g = dot(ls.wi, si.geometric_normal);
      const bool through = kGlass && cos_g < 0 && bsdf.p_glass > 0;  // through rough glass
      if (ls.pdf > 0 && !is_black(ls.li) && (cos_g > 0 || through)) {
        const Vec3f wi_local = frame.to_local(ls.wi);
        const BsdfEval e = eval_bsdf(bsdf, wi_local);
        if (!is_black(e.f)) {
          Ray3f shadow{through ? far_side_origin(si, ls.wi) : origin, ls.wi, 0.0f,
                       std::isfinite(ls.distance) ? ls.distance * (1.0f - kShadowRayShortening) : 3.0e38f};
          ++rays;
          if (!tr.accel.occluded(shadow)) {
            const float w = (ls.delta || !use_bsdf_hits) ? 1.0f : power_heuristic(ls.pdf, e.pdf);
            // (One expression for both cases: the same arithmetic as without media.)
            Rgb li = ls.li;
            if (kGlass && (in_medium || through)) [[unlikely]] {
              Rgb sigma = sigma_a;
              if (!through || medium_beyond(&sigma)) li *= transmittance(sigma, ls.distance);
            }
            radiance += beta * e.f * li * (std::abs(wi_local.z) * w / ls.pdf);
          }
        }
      }
    }

    // Continue the path with the BSDF sample.
    if (!bs) break;
    const Vec3f wi = normalize(frame.to_world(bs->wi));
    // The true surface must agree with the shading frame on the side wi leaves to: no light
    // leaks through an opaque surface, none is reflected from inside glass.
    const float cos_g = dot(wi, si.geometric_normal);
    if ((kGlass && bs->transmitted) ? cos_g >= 0 : cos_g <= 0) break;
    beta *= bs->weight;
    if (kBesideLightTracing && vertex == 1) first_bounce_delta = bs->delta;
    if (kGlass) eta_scale *= bs->eta_scale;
    prev_delta = bs->delta;
    prev_bsdf_pdf = bs->pdf;
    prev_position = si.position;
    prev_normal = si.shading_normal;
    if (kGlass && bs->transmitted) [[unlikely]] in_medium = medium_beyond(&sigma_a);

    // Russian roulette (unbiased: survivors are divided by the survival probability).
    if (vertex >= kRouletteFromVertex) {
      const float u_roulette = sampler.get_1d();
      const float survive = std::min(1.0f, max_component(beta) * eta_scale);
      if (!(u_roulette < survive)) break;
      beta /= survive;
    }
    ray = Ray3f{(kGlass && bs->transmitted) ? far_side_origin(si, wi) : origin, wi};
  }
  *scene_rays += rays;
  return radiance;
}

}  // namespace

Rgb trace_path(const PathTracer& tr, const Ray3f& camera_ray, const std::optional<Hit>& first_hit, Sampler& sampler,
               uint64_t* scene_rays) {
  return tr.materials.has_glass() ? trace_path_in<true, false>(tr, camera_ray, first_hit, sampler, scene_rays)
                                  : trace_path_in<false, false>(tr, camera_ray, first_hit, sampler, scene_rays);
}

Rgb trace_path_beside_light_tracing(const PathTracer& tr, const Ray3f& camera_ray, const std::optional<Hit>& first_hit,
                                    Sampler& sampler, uint64_t* scene_rays) {
  return tr.materials.has_glass() ? trace_path_in<true, true>(tr, camera_ray, first_hit, sampler, scene_rays)
                                  : trace_path_in<false, true>(tr, camera_ray, first_hit, sampler, scene_rays);
}

}  // namespace lr
