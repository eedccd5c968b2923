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

}  // namespace

Rgb trace_path(const PathTracer& tr, const Ray3f& camera_ray, const std::optional<Hit>& first_hit, Sampler& sampler,
               uint64_t* scene_rays) {
  const bool use_nee = tr.transport != LightTransport::BsdfSamplingOnly;
  const bool use_bsdf_hits = tr.transport != LightTransport::LightSamplingOnly;
  Rgb radiance{0, 0, 0};
  Rgb beta{1, 1, 1};
  Ray3f ray = camera_ray;
  // The previous scattering vertex, for the MIS weight of emitters found by BSDF sampling.
  float prev_bsdf_pdf = 0;
  Vec3f prev_position, prev_normal;
  uint64_t rays = 0;

  for (int vertex = 1;; ++vertex) {
    ++rays;
    const std::optional<Hit> hit = vertex == 1 ? first_hit : tr.accel.intersect(ray);
    if (!hit) {
      if (tr.lights.has_environment() && (vertex == 1 || use_bsdf_hits)) {
        const Rgb le = tr.lights.eval_environment(ray.direction);
        float w = 1;
        if (vertex > 1 && use_nee) w = power_heuristic(prev_bsdf_pdf, tr.lights.pdf_environment(prev_normal, ray.direction));
        radiance += beta * le * w;
      }
      break;
    }
    const SurfaceInteraction si = tr.accel.interaction(ray, *hit);
    const Vec3f wo = -ray.direction;

    if (tr.materials.is_emissive(si.material) && (vertex == 1 || use_bsdf_hits)) {
      const Rgb le = tr.lights.emitted_at_hit(si.instance, si.triangle, si.uv, wo);
      if (!is_black(le)) {
        float w = 1;
        if (vertex > 1 && use_nee)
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
    // Both rays that leave this vertex (shadow and continuation) go to the side the
    // geometric normal faces (checked below), so they share one offset origin.
    const Vec3f origin = offset_ray_origin(si.position, si.geometric_normal, si.geometric_normal);

    // Next-event estimation: one light sample, weighted against BSDF sampling.
    if (use_nee) {
      const LightSample ls = tr.lights.sample_in_frame(si.position, frame, u_choice.x, u_light);
      if (ls.pdf > 0 && !is_black(ls.li) && dot(ls.wi, si.geometric_normal) > 0) {
        const Vec3f wi_local = frame.to_local(ls.wi);
        const BsdfEval e = eval_bsdf(bsdf, wi_local);
        if (!is_black(e.f)) {
          Ray3f shadow{origin, ls.wi, 0.0f,
                       std::isfinite(ls.distance) ? ls.distance * (1.0f - kShadowRayShortening) : 3.0e38f};
          ++rays;
          if (!tr.accel.occluded(shadow)) {
            const float w = (ls.delta || !use_bsdf_hits) ? 1.0f : power_heuristic(ls.pdf, e.pdf);
            radiance += beta * e.f * ls.li * (wi_local.z * w / ls.pdf);
          }
        }
      }
    }

    // Continue the path by sampling the BSDF.
    const std::optional<BsdfSample> bs = sample_bsdf(bsdf, u_choice.y, u_bsdf);
    if (!bs) break;
    const Vec3f wi = normalize(frame.to_world(bs->wi));
    if (dot(wi, si.geometric_normal) <= 0) break;  // below the true surface: no light leaks
    beta *= bs->weight;
    prev_bsdf_pdf = bs->pdf;
    prev_position = si.position;
    prev_normal = si.shading_normal;

    // Russian roulette (unbiased: survivors are divided by the survival probability).
    if (vertex >= kRouletteFromVertex) {
      const float u_roulette = sampler.get_2d().x;
      const float survive = std::min(1.0f, max_component(beta));
      if (!(u_roulette < survive)) break;
      beta /= survive;
    }
    ray = Ray3f{origin, wi};
  }
  *scene_rays += rays;
  return radiance;
}

}  // namespace lr
