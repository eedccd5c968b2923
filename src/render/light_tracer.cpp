#include "render/light_tracer.h"

#include <algorithm>
#include <cmath>

#include "render/manifold_joins.h"

namespace lr {

namespace {

// Shadow rays stop this fraction short of the camera point (as the path tracer's stop short
// of the light's point).
constexpr float kShadowRayShortening = 1e-4f;
// Russian roulette starts at this light-path vertex (as the path tracer's, from the camera).
constexpr int kRouletteFromVertex = 3;

bool is_black(Rgb c) { return c.x <= 0 && c.y <= 0 && c.z <= 0; }

Rgb transmittance(Rgb sigma_a, float d) {
  Rgb t;
  for (int c = 0; c < 3; ++c) t[c] = sigma_a[c] > 0 ? std::exp(-sigma_a[c] * d) : 1.0f;
  return t;
}

// The segment from a joined surface point (si; its ray starts at origin) to the camera: the
// camera sees the point (accel.h's Visibility) and nothing blocks the way.
bool visible(const Accel& accel, const SurfaceInteraction& si, Vec3f origin, const CameraConnection& c,
             uint64_t* rays) {
  if (!accel.camera_sees(si, c.direction)) return false;
  ++*rays;
  return !accel.occluded(Ray3f{origin, c.direction, 0.0f, c.distance * (1.0f - kShadowRayShortening)},
                         Visibility::TowardCamera);
}

// The surface as the camera sees it: the path tracer's interaction for a camera ray that
// arrives from the side of `toward_camera` (normals flipped to that side, the face with them).
SurfaceInteraction seen_from(const SurfaceInteraction& si, Vec3f toward_camera) {
  if (dot(toward_camera, si.geometric_normal) >= 0) return si;
  SurfaceInteraction s = si;
  s.geometric_normal = -si.geometric_normal;
  s.shading_normal = -si.shading_normal;
  s.front_face = !si.front_face;
  return s;
}

}  // namespace

void add_lamp_point_join_requests(const LampPointJoins& joins, std::vector<CameraImportance::JoinRequest>* requests) {
  if (joins.lamp) requests->push_back({.point = joins.y.position, .u = joins.u_lamp, .wavelength_nm = joins.wavelength_nm});
  if (joins.highlight) requests->push_back(joins.highlight->request);
}

void splat_lamp_point_joins(const LightTracer& tr, const LampPointJoins& joins,
                            std::span<const std::optional<CameraConnection>> connections, std::vector<FilmSplat>* splats,
                            LightPathStats* stats) {
  size_t next = 0;
  if (joins.lamp) {
    ++stats->joins;
    if (const std::optional<CameraConnection>& c = connections[next++]) {
      ++stats->joins_passed;
      const LightOrigin& y = joins.y;
      // (The lamp's emitting side is the one the camera sees of it.)
      const Rgb le = tr.lights.emitted_from(y, c->direction, c->distance);
      ++stats->scene_rays;
      if (!is_black(le) &&
          !tr.accel.occluded(Ray3f{offset_ray_origin(y.position, y.normal, c->direction), c->direction, 0.0f,
                                   c->distance * (1.0f - kShadowRayShortening)},
                             Visibility::TowardCamera)) {
        const double cos_y = std::abs(double(dot(c->direction, y.normal)));
        double w = 1;
        if (c->pdf_direction > 0) {
          // The camera's density of the same path per unit area of y (its direction's
          // density, to area by cos θ_y / r^2) against the light's.
          const double p_camera = c->pdf_direction * cos_y / (double(c->distance) * double(c->distance));
          const double p_light = double(y.pdf);
          w = p_light * p_light / (p_light * p_light + p_camera * p_camera);
        }
        splats->push_back({c->raster, le * float(cos_y * c->weight / double(y.pdf) * w)});
      }
    }
  }
  if (joins.highlight) ManifoldJoins::splat_highlight(*joins.highlight, connections[next++], splats);
}

void trace_light_path(const LightTracer& tr, Sampler& sampler, double wavelength_nm, std::vector<FilmSplat>* splats,
                      LightPathStats* stats, LampPointJoins* lamp_point_joins) {
  *lamp_point_joins = LampPointJoins{};
  const Vec2f u_select = sampler.get_2d();
  const Vec2f u_position = sampler.get_2d();
  const Vec2f u_direction = sampler.get_2d();
  const Vec2d u_lamp = tr.join_lamps ? sampler.get_2d_double() : Vec2d{0, 0};
  const Vec2d u_highlight = tr.manifold ? sampler.get_2d_double() : Vec2d{0, 0};
  Ray3f ray;
  std::optional<Hit> hit;
  Rgb beta;
  // Caustic paths only (integrator.h): y0 -> y1 (a delta bounce) -> ... -> a joined vertex
  // y_k, k >= 2: at least three vertices after the camera.
  if (tr.lights.picks_distant(u_select.x)) {
    if (tr.max_depth < 3) return;
    // The environment or a directional light: a ray from the disk beyond the scene.
    const std::optional<DistantLightRay> d = tr.lights.sample_distant(u_select.x, u_position, u_direction);
    if (!d) return;
    ray = Ray3f{d->origin, d->direction};
    ++stats->scene_rays;
    hit = tr.accel.intersect(ray);
    if (!hit) return;
    beta = d->beta;
  } else {
    const std::optional<LightOrigin> origin = tr.lights.sample_origin(u_select.x, u_position);
    if (!origin) return;
    LampPointJoins& lamp = *lamp_point_joins;
    lamp.y = *origin;
    lamp.u_lamp = u_lamp;
    lamp.wavelength_nm = wavelength_nm;
    lamp.lamp = tr.join_lamps && !origin->punctual && tr.max_depth >= 1;
    // The highlights join: camera <- a specular chain <- this point (at least two vertices
    // after the camera; the join checks each chain's length).
    if (tr.manifold && tr.max_depth >= 2 && !origin->punctual)
      lamp.highlight = tr.manifold->draw_highlight(*origin, u_highlight, wavelength_nm, tr.max_depth);
    if (tr.max_depth < 3) return;
    const std::optional<LightDirection> dir = tr.lights.sample_direction(*origin, u_direction);
    if (!dir) return;
    const bool area = origin->punctual == nullptr;
    ray = Ray3f{area ? offset_ray_origin(origin->position, origin->normal, dir->direction) : origin->position,
                dir->direction};
    ++stats->scene_rays;
    hit = tr.accel.intersect(ray);
    if (!hit) return;
    const float cos_out = area ? std::abs(dot(origin->normal, dir->direction)) : 1.0f;
    beta = tr.lights.emitted_from(*origin, dir->direction, hit->t) * (cos_out / (origin->pdf * dir->pdf));
  }
  Rgb sigma_a{0, 0, 0};
  bool in_medium = false;

  for (int vertex = 1;; ++vertex) {
    if (in_medium) beta *= transmittance(sigma_a, hit->t);
    if (is_black(beta) || !is_finite(beta)) return;
    const SurfaceInteraction si = tr.accel.interaction(ray, *hit);
    const Vec3f wi = -ray.direction;  // toward the light
    // Veach eq. 5.19's arrival factor: the shading cosine where the path tracer's integrand
    // has it, over the geometric cosine the area density of this vertex has.
    const float cos_g_in = std::abs(dot(wi, si.geometric_normal));
    if (!(cos_g_in > 0)) return;
    const float arrival = std::abs(dot(wi, si.shading_normal)) / cos_g_in;

    const Bsdf bsdf = tr.materials.bsdf_at(si);
    const Framef frame = Framef::from_normal(si.shading_normal);
    const BsdfAtWo at_light = prepare_bsdf(bsdf, frame.to_local(wi));

    if (vertex >= 2 && vertex + 1 <= tr.max_depth && !at_light.all_delta()) {
      const Vec2d u_join = sampler.get_2d_double();
      ++stats->joins;
      if (const std::optional<CameraConnection> c = tr.camera.connect(si.position, u_join, wavelength_nm)) {
        ++stats->joins_passed;
        const SurfaceInteraction view = seen_from(si, c->direction);
        const bool through = view.front_face != si.front_face;  // the camera looks through the surface
        const Framef view_frame = through ? Framef::from_normal(view.shading_normal) : frame;
        const BsdfAtWo at_camera = through ? prepare_bsdf(tr.materials.bsdf_at(view), view_frame.to_local(c->direction))
                                           : prepare_bsdf(bsdf, frame.to_local(c->direction));
        const BsdfEval e = eval_bsdf(at_camera, view_frame.to_local(wi));
        const float cos_g_out = std::abs(dot(c->direction, si.geometric_normal));
        if (!is_black(e.f) && visible(tr.accel, si, offset_ray_origin(si.position, si.geometric_normal, c->direction),
                                      *c, &stats->scene_rays))
          splats->push_back({c->raster, beta * e.f * float(double(arrival * cos_g_out) * c->weight)});
      }
    }
    if (vertex + 2 > tr.max_depth) return;
    // A first bounce without a delta lobe starts no caustic: nothing to sample.
    if (vertex == 1 && !at_light.smooth && !(at_light.p_glass > 0 && at_light.glass.smooth)) return;

    const Vec2f u_choice = sampler.get_2d();  // (BSDF lobe, roulette)
    const Vec2f u_bsdf = sampler.get_2d();
    const std::optional<BsdfSample> bs = sample_bsdf(at_light, u_choice.x, u_bsdf);
    if (!bs) return;
    const Vec3f out = normalize(frame.to_world(bs->wi));
    const float cos_g_out = dot(out, si.geometric_normal);
    if (bs->transmitted ? cos_g_out >= 0 : cos_g_out <= 0) return;
    const float cos_s_out = std::abs(bs->wi.z);
    if (!(cos_s_out > 0)) return;
    // The light tracer's paths are caustics: their first bounce is a delta lobe.
    if (vertex == 1 && !bs->delta) return;
    // The adjoint of the sampled radiance weight: eta^2 back for a refraction (eq. 5.12),
    // the shading-normal correction (eq. 5.19).
    Rgb factor = bs->weight * (bs->eta_scale * arrival * std::abs(cos_g_out) / cos_s_out);
    if (vertex >= kRouletteFromVertex) {
      const float survive = std::min(1.0f, max_component(factor));
      if (!(u_choice.y < survive)) return;
      factor /= survive;
    }
    beta *= factor;
    if (bs->transmitted && tr.materials.is_volume_boundary(si.material)) {
      in_medium = si.front_face;
      sigma_a = si.front_face ? tr.materials.absorption(si.material) : Rgb{0, 0, 0};
    }
    ray = Ray3f{offset_ray_origin(si.position, si.geometric_normal, out), out};
    ++stats->scene_rays;
    hit = tr.accel.intersect(ray);
    if (!hit) return;
  }
}

}  // namespace lr
