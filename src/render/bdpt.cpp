#include "render/bdpt.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"

namespace lr {

namespace {

using Kind = PathVertex::Kind;

// Shadow rays stop this fraction short of their far end (as the other integrators' do).
constexpr float kShadowRayShortening = 1e-4f;
// Russian roulette starts at this vertex of either subpath (as in the other integrators).
constexpr int kRouletteFromVertex = 3;

bool is_black(Rgb c) { return c.x <= 0 && c.y <= 0 && c.z <= 0; }

Rgb transmittance(Rgb sigma_a, float d) {
  Rgb t;
  for (int c = 0; c < 3; ++c) t[c] = sigma_a[c] > 0 ? std::exp(-sigma_a[c] * d) : 1.0f;
  return t;
}

bool on_surface(const PathVertex& v) { return v.kind == Kind::Surface || v.kind == Kind::AreaLight; }

// A solid-angle density at point `from` of the direction toward `to`, as an area density at
// `to` (Veach eq. 8.10: dω = |cos θ_to| dA / r^2). Toward a distant light it stays a solid angle.
double to_area(double pdf_sa, Vec3f from, const PathVertex& to) {
  if (to.kind == Kind::DistantLight) return pdf_sa;
  const Vec3f d = to.si.position - from;
  const double r2 = double(length_squared(d));
  if (!(r2 > 0)) return 0.0;
  const double cos_to = on_surface(to) ? std::abs(double(dot(to.si.geometric_normal, d))) / std::sqrt(r2) : 1.0;
  return pdf_sa * cos_to / r2;
}

double to_area(double pdf_sa, const PathVertex& from, const PathVertex& to) {
  return to_area(pdf_sa, from.si.position, to);
}

// The BSDF of a surface vertex as seen from the side of wo (world, unit), ready for wo.
struct BsdfView {
  Framef frame;
  BsdfAtWo at;
  BsdfEval eval(Vec3f wi) const { return eval_bsdf(at, frame.to_local(wi)); }
};

BsdfView arrival_view(const PathVertex& v) { return {v.frame, v.at_arrival}; }

BsdfView view_from(const MaterialTable& materials, const PathVertex& v, Vec3f wo) {
  if (dot(wo, v.si.geometric_normal) >= 0) return {v.frame, prepare_bsdf(v.bsdf, v.frame.to_local(wo))};
  // Through the surface (rough glass): the surface as a ray from wo's side meets it.
  SurfaceInteraction s = v.si;
  s.geometric_normal = -s.geometric_normal;
  s.shading_normal = -s.shading_normal;
  s.front_face = !s.front_face;
  const Framef frame = Framef::from_normal(s.shading_normal);
  return {frame, prepare_bsdf(materials.bsdf_at(s), frame.to_local(wo))};
}

// Whether a surface vertex can send light toward w (unit): to its arrival side, or through
// it where it transmits.
bool faces(const PathVertex& v, Vec3f w) { return dot(w, v.si.geometric_normal) > 0 || v.at_arrival.p_glass > 0; }

// The medium a ray leaving surface vertex v along w travels in.
bool medium_toward(const MaterialTable& materials, const PathVertex& v, Vec3f w, Rgb* sigma_a) {
  if (dot(w, v.si.geometric_normal) > 0 || !materials.is_volume_boundary(v.si.material)) {
    *sigma_a = v.sigma_a;
    return v.in_medium;
  }
  *sigma_a = v.si.front_face ? materials.absorption(v.si.material) : Rgb{0, 0, 0};
  return v.si.front_face;
}

// visibility: Visibility::TowardCamera for the joins to the camera (accel.h).
bool unoccluded(const Accel& accel, Vec3f origin, Vec3f direction, float distance, uint64_t* rays,
                Visibility visibility = Visibility::Scene) {
  ++*rays;
  const float t_max = std::isfinite(distance) ? distance * (1.0f - kShadowRayShortening) : 3.0e38f;
  return !accel.occluded(Ray3f{origin, direction, 0.0f, t_max}, visibility);
}

// Density with which a light subpath starts at light vertex v (area; solid angle for a
// distant light).
double light_origin_pdf(const LightSet& lights, const PathVertex& v) {
  if (v.kind == Kind::DistantLight) return lights.pdf_environment_direction(v.w_arrival);
  return v.origin.pdf;
}

// Density with which the light subpath, starting at light vertex `light`, makes its next
// vertex at surface vertex v.
double light_pdf_toward(const LightSet& lights, const PathVertex& light, const PathVertex& v) {
  if (light.kind == Kind::DistantLight)
    return double(lights.pdf_distant_position()) * std::abs(double(dot(v.si.geometric_normal, light.w_arrival)));
  const Vec3f d = normalize(v.si.position - light.si.position);
  return to_area(lights.pdf_emission_direction(light.origin, d), light, v);
}

// Extends `path` (its last vertex the origin of `ray`, whose closest hit is `hit`) by a
// random walk of BSDF samples, to at most max_vertices vertices. pdf_sa: the density of
// ray's direction at its origin (solid angle; from a distant light, the disk's area density).
// importance: a light subpath (adjoint weights); else a camera subpath, which ends at the
// environment with a DistantLight vertex when it escapes.
void random_walk(const BidirectionalTracer& tr, Sampler& sampler, Ray3f ray, std::optional<Hit> hit, Rgb beta,
                 double pdf_sa, bool importance, size_t max_vertices, std::vector<PathVertex>& path, uint64_t* rays) {
  Rgb sigma_a{0, 0, 0};
  bool in_medium = false;
  float eta_scale = 1;  // camera subpath: the product of eta^2, for the roulette (integrator.cpp)
  while (path.size() < max_vertices) {
    if (!hit) {
      if (!importance && tr.lights.has_environment()) {
        PathVertex env;
        env.kind = Kind::DistantLight;
        env.w_arrival = ray.direction;
        env.beta = beta;
        env.pdf_fwd = pdf_sa;
        path.push_back(env);
      }
      return;
    }
    if (in_medium) beta *= transmittance(sigma_a, hit->t);
    if (is_black(beta) || !is_finite(beta)) return;
    // Built in place (a vertex is some 500 bytes): dropped again if the ray grazes it.
    PathVertex& v = path.emplace_back();
    const PathVertex& prev = path[path.size() - 2];
    v.kind = Kind::Surface;
    v.si = tr.accel.interaction(ray, *hit);
    v.w_arrival = -ray.direction;
    v.sigma_a = sigma_a;
    v.in_medium = in_medium;
    const float cos_g_in = std::abs(dot(v.w_arrival, v.si.geometric_normal));
    if (!(cos_g_in > 0)) {
      path.pop_back();
      return;
    }
    v.pdf_fwd = prev.kind == Kind::DistantLight ? pdf_sa * double(cos_g_in) : to_area(pdf_sa, prev, v);
    // Light subpath: Veach eq. 5.19's arrival factor (light_tracer.h).
    const float arrival = importance ? std::abs(dot(v.w_arrival, v.si.shading_normal)) / cos_g_in : 1.0f;
    v.bsdf = tr.materials.bsdf_at(v.si);
    v.frame = Framef::from_normal(v.si.shading_normal);
    v.at_arrival = prepare_bsdf(v.bsdf, v.frame.to_local(v.w_arrival));
    v.connectible = !v.at_arrival.all_delta();
    v.beta = beta * arrival;
    if (path.size() >= max_vertices) return;

    PathVertex& cur = v;
    const Vec2f u_choice = sampler.get_2d();  // (BSDF lobe, roulette)
    const Vec2f u_bsdf = sampler.get_2d();
    const std::optional<BsdfSample> bs = sample_bsdf(cur.at_arrival, u_choice.x, u_bsdf);
    if (!bs) return;
    const Vec3f out = normalize(cur.frame.to_world(bs->wi));
    const float cos_g_out = dot(out, cur.si.geometric_normal);
    if (bs->transmitted ? cos_g_out >= 0 : cos_g_out <= 0) return;
    Rgb factor = bs->weight;
    if (importance) {
      // The adjoint of the sampled radiance weight (light_tracer.h).
      const float cos_s_out = std::abs(bs->wi.z);
      if (!(cos_s_out > 0)) return;
      factor *= bs->eta_scale * arrival * std::abs(cos_g_out) / cos_s_out;
    } else {
      eta_scale *= bs->eta_scale;
    }
    // The vertex before: its density from this one's side. A delta lobe has none (0 stands
    // for "a delta": the weights skip it, Veach 10.3.5).
    PathVertex& before = path[path.size() - 2];
    if (bs->delta) {
      cur.delta = true;
      pdf_sa = 0;
      before.pdf_rev = 0;
    } else {
      pdf_sa = bs->pdf;
      before.pdf_rev = to_area(view_from(tr.materials, cur, out).eval(cur.w_arrival).pdf, cur, before);
    }
    if (int(path.size()) - 1 >= kRouletteFromVertex) {
      const float survive =
          std::min(1.0f, importance ? max_component(factor) : max_component(beta * factor) * eta_scale);
      if (!(u_choice.y < survive)) return;
      factor /= survive;
    }
    beta *= factor;
    if (bs->transmitted && tr.materials.is_volume_boundary(cur.si.material)) {
      in_medium = cur.si.front_face;
      sigma_a = cur.si.front_face ? tr.materials.absorption(cur.si.material) : Rgb{0, 0, 0};
    }
    ray = Ray3f{offset_ray_origin(cur.si.position, cur.si.geometric_normal, out), out};
    ++*rays;
    hit = tr.accel.intersect(ray);
  }
}

// The light subpath y0 y1 ... (at most max_vertices vertices).
void trace_light_subpath(const BidirectionalTracer& tr, Sampler& sampler, size_t max_vertices,
                         std::vector<PathVertex>& path, uint64_t* rays) {
  path.clear();
  const Vec2f u_select = sampler.get_2d();
  const Vec2f u_position = sampler.get_2d();
  const Vec2f u_direction = sampler.get_2d();
  PathVertex y0;
  if (tr.lights.picks_distant(u_select.x)) {
    const std::optional<DistantLightRay> d = tr.lights.sample_distant(u_select.x, u_position, u_direction);
    if (!d) return;
    y0.kind = Kind::DistantLight;
    y0.w_arrival = -d->direction;
    y0.delta_light = d->delta_direction;
    y0.pdf_fwd = d->pdf_direction;
    path.push_back(y0);
    const Ray3f ray{d->origin, d->direction};
    ++*rays;
    random_walk(tr, sampler, ray, tr.accel.intersect(ray), d->beta, tr.lights.pdf_distant_position(), true,
                max_vertices, path, rays);
    return;
  }
  const std::optional<LightOrigin> origin = tr.lights.sample_origin(u_select.x, u_position);
  if (!origin) return;
  const bool area = origin->punctual == nullptr;
  y0.kind = area ? Kind::AreaLight : Kind::PointLight;
  y0.delta_light = !area;
  y0.origin = *origin;
  y0.si.position = origin->position;
  y0.si.geometric_normal = origin->normal;
  y0.pdf_fwd = origin->pdf;
  path.push_back(y0);
  const std::optional<LightDirection> dir = tr.lights.sample_direction(*origin, u_direction);
  if (!dir || max_vertices < 2) return;
  const Ray3f ray{area ? offset_ray_origin(origin->position, origin->normal, dir->direction) : origin->position,
                  dir->direction};
  ++*rays;
  const std::optional<Hit> hit = tr.accel.intersect(ray);
  if (!hit) return;
  const float cos_out = area ? std::abs(dot(origin->normal, dir->direction)) : 1.0f;
  const Rgb beta = tr.lights.emitted_from(*origin, dir->direction, hit->t) * (cos_out / (origin->pdf * dir->pdf));
  random_walk(tr, sampler, ray, hit, beta, dir->pdf, true, max_vertices, path, rays);
}

// Replacements of four vertices' densities (and two delta flags) for one strategy: those
// the join itself makes (Veach 10.3.4). Unset entries keep the subpath's values.
struct JoinDensities {
  double pt_rev = -1, pt_minus_rev = -1, qs_rev = -1, qs_minus_rev = -1;
};

// The power heuristic's weight of strategy (s, t) over every strategy that makes the same
// path: 1 / sum_i (p_i / p_{s,t})^2, the ratios walked outward from the join along each
// subpath (Veach eq. 10.9; pbrt-v4's form). qs_override: the s = 1 strategy's light vertex.
double mis_weight(const std::vector<PathVertex>& light, const std::vector<PathVertex>& camera, int s, int t,
                  const PathVertex* qs_override, const JoinDensities& j) {
  auto remap0 = [](double p) { return p != 0 ? p : 1.0; };
  auto light_at = [&](int i) -> const PathVertex& {
    return (i == s - 1 && qs_override) ? *qs_override : light[size_t(i)];
  };
  auto fwd_rev = [&](bool camera_side, int i, double* fwd, double* rev) {
    const PathVertex& v = camera_side ? camera[size_t(i)] : light_at(i);
    // z_1 joined as the light's own vertex (s' = 1, t' = 1) is compared with that join's density.
    *fwd = camera_side && i == 1 && s + t == 2 ? v.pdf_fwd_against_light_join : v.pdf_fwd;
    *rev = v.pdf_rev;
    if (camera_side && i == t - 1 && j.pt_rev >= 0) *rev = j.pt_rev;
    if (camera_side && i == t - 2 && j.pt_minus_rev >= 0) *rev = j.pt_minus_rev;
    if (!camera_side && i == s - 1 && j.qs_rev >= 0) *rev = j.qs_rev;
    if (!camera_side && i == s - 2 && j.qs_minus_rev >= 0) *rev = j.qs_minus_rev;
  };
  // The joined vertices are joined through non-delta lobes.
  auto camera_delta = [&](int i) { return i == t - 1 ? false : camera[size_t(i)].delta; };
  auto light_delta = [&](int i) { return i == s - 1 ? false : light_at(i).delta; };

  double sum = 0;
  double r = 1;
  for (int i = t - 1; i > 0; --i) {
    double fwd, rev;
    fwd_rev(true, i, &fwd, &rev);
    r *= remap0(rev) / remap0(fwd);
    // t' = 1 joins z_1 to the camera: a surface vertex of the light subpath, or the light's
    // own vertex (s' = 1: an area light; the environment is never joined).
    const bool joinable = i > 1 || camera[1].kind != Kind::DistantLight;
    if (!camera_delta(i) && !camera_delta(i - 1) && joinable) sum += r * r;
  }
  r = 1;
  for (int i = s - 1; i >= 0; --i) {
    double fwd, rev;
    fwd_rev(false, i, &fwd, &rev);
    r *= remap0(rev) / remap0(fwd);
    const bool delta_before = i > 0 ? light_delta(i - 1) : light_at(0).delta_light;
    if (!light_delta(i) && !delta_before) sum += r * r;
  }
  return 1.0 / (1.0 + sum);
}

// ---- The caustic joins' share of paths the other strategies make (render/manifold_joins.h) ----

// Whether vertices [first, first + k) of a subpath are delta vertices that go on to their next
// vertex (after_last after the last) as a chain of the manifold joins does: one reflection,
// two refractions on one mesh placement, or two reflections on two.
bool is_chain(const std::vector<PathVertex>& path, int first, int k, Vec3f after_last, ManifoldJoins::Chain* kind) {
  if (k < 1 || k > ManifoldJoins::kMaxChainVertices || first < 1 || first + k > int(path.size())) return false;
  Vec3f x[ManifoldJoins::kMaxChainVertices], normals[ManifoldJoins::kMaxChainVertices];
  uint32_t instances[ManifoldJoins::kMaxChainVertices];
  for (int i = 0; i < k; ++i) {
    const PathVertex& v = path[size_t(first + i)];
    if (v.kind != Kind::Surface || !v.delta) return false;
    x[i] = v.si.position;
    normals[i] = v.si.geometric_normal;
    instances[i] = v.si.instance;
  }
  const std::optional<ManifoldJoins::Chain> c =
      ManifoldJoins::chain_of(std::span<const Vec3f>(x, size_t(k)), std::span<const Vec3f>(normals, size_t(k)),
                              std::span<const uint32_t>(instances, size_t(k)), after_last);
  if (c) *kind = *c;
  return c.has_value();
}

// Whether the camera sees its vertex i through delta vertices only, at least one (camera[1]
// .. camera[i-1] all delta): the only vertices where the caustic joins run. There no other
// strategy than s = 0 makes a path camera -> delta ... -> z -> chain -> light (every join of
// BDPT needs two non-delta ends, and z is the only non-delta vertex), so the caustic joins
// take paths that nothing else finds, their weight against s = 0 is the full power heuristic,
// and the light subpath's strategies keep theirs. (Caustics seen directly or after a diffuse
// bounce are light tracing's t = 1 and the s >= 2 joins.)
bool seen_through_delta_only(const std::vector<PathVertex>& camera, int i) {
  if (i < 2) return false;
  for (int j = 1; j < i; ++j)
    if (!camera[size_t(j)].delta) return false;
  return true;
}

// 1 - α for a camera subpath that ends on an area light after a chain: camera[t-2-k] = z,
// k delta vertices, camera[t-1] = the light's point (origin y).
double camera_caustic_keep(const BidirectionalTracer& tr, const std::vector<PathVertex>& camera, int t,
                           const LightOrigin& y) {
  for (int k = 1; k <= 2; ++k) {
    ManifoldJoins::Chain kind;
    const int zi = t - 2 - k;
    // (Two reflections on two objects are a highlights chain only.)
    if (zi < 1 || !is_chain(camera, zi + 1, k, y.position, &kind) || kind == ManifoldJoins::Chain::TwoReflections)
      continue;
    const PathVertex& z = camera[size_t(zi)];
    if (z.kind != Kind::Surface || z.delta || !seen_through_delta_only(camera, zi)) continue;
    Vec3f x[2];
    for (int i = 0; i < k; ++i) x[i] = camera[size_t(zi + 1 + i)].si.position;
    const double pdf_z = arrival_view(z).eval(normalize(x[0] - z.si.position)).pdf;
    return 1.0 - tr.manifold->caustic_share(z.si, z.in_medium, z.w_arrival, pdf_z, y,
                                            camera[size_t(zi + 1)].si.instance, kind,
                                            std::span<const Vec3f>(x, size_t(k)));
  }
  return 1.0;
}

// Whether light vertex i is joined to the camera (t = 1) through connect: a surface vertex
// with a non-delta lobe, or an area light's own vertex (s = 1; through a lens that reflects
// twice it is joined along every ghost instead, connect_along_every_ghost).
bool joins_through_connect(const BidirectionalTracer& tr, const std::vector<PathVertex>& light, int i) {
  if (i + 1 > tr.max_depth) return false;
  if (i == 0) return light[0].kind == Kind::AreaLight && !tr.camera.traces_every_ghost();
  return light[size_t(i)].connectible;
}

}  // namespace

void trace_light_side(const BidirectionalTracer& tr, Sampler& light_sampler, double wavelength_nm, LightSubpath* side,
                      LightPathStats* stats) {
  std::vector<PathVertex>& light = side->vertices;
  trace_light_subpath(tr, light_sampler, size_t(tr.max_depth), light, &stats->scene_rays);
  side->lens_samples.clear();
  for (size_t i = 0; i < light.size(); ++i) side->lens_samples.push_back(light_sampler.get_2d_double());
  // Manifold joins: the light point through a specular chain to the lens (at least 2 vertices
  // after the camera; the joins check each chain's length).
  side->highlight.reset();
  if (tr.manifold && tr.max_depth >= 2 && !light.empty() && light[0].kind == Kind::AreaLight)
    side->highlight =
        tr.manifold->draw_highlight(light[0].origin, light_sampler.get_2d_double(), wavelength_nm, tr.max_depth);
}

void add_camera_join_requests(const BidirectionalTracer& tr, const LightSubpath& side, double wavelength_nm,
                              std::vector<CameraImportance::JoinRequest>* requests) {
  for (int i = 0; i < int(side.vertices.size()); ++i)
    if (joins_through_connect(tr, side.vertices, i))
      requests->push_back({.point = side.vertices[size_t(i)].si.position,
                           .u = side.lens_samples[size_t(i)],
                           .wavelength_nm = wavelength_nm});
  if (side.highlight) requests->push_back(side.highlight->request);
}

void splat_camera_joins(const BidirectionalTracer& tr, LightSubpath& side,
                        std::span<const std::optional<CameraConnection>> joins, double wavelength_nm,
                        std::vector<FilmSplat>* splats, LightPathStats* stats) {
  const std::vector<PathVertex>& light = side.vertices;
  const std::vector<PathVertex> no_camera_subpath;  // the t = 1 weights read the light subpath alone
  const int s_max = int(light.size());
  size_t next_join = 0;

  // s = 1, t = 1: an area light's own vertex joined to the camera through the lens, weighted
  // against the camera subpath that hits it (s = 0). Through a reflecting lens this finds a
  // lamp's ghosts with every light path, where a camera ray finds them only when it leaves the
  // lens toward the lamp after its reflections (docs/lens-flare.md). A point light is seen by
  // neither strategy, as by the path tracer.
  if (s_max >= 1 && light[0].kind == Kind::AreaLight && tr.max_depth >= 1) {
    const PathVertex& y0 = light[0];
    ++stats->joins;
    std::vector<CameraConnection>& lens_paths = side.light_vertex_joins;
    lens_paths.clear();
    // Every lens path starts on the same segment from the lamp to the front-plane point.
    Rgb le{0, 0, 0};
    const auto segment_passes = [&](Vec3f direction, float distance) {
      le = tr.lights.emitted_from(y0.origin, direction, distance);
      // (The lamp's emitting side is the one the camera sees of it.)
      return !is_black(le) && unoccluded(tr.accel, offset_ray_origin(y0.si.position, y0.si.geometric_normal, direction),
                                         direction, distance, &stats->scene_rays, Visibility::TowardCamera);
    };
    if (tr.camera.traces_every_ghost()) {
      tr.camera.connect_along_every_ghost(y0.si.position, side.lens_samples[0], wavelength_nm, segment_passes,
                                          &lens_paths);
    } else if (const std::optional<CameraConnection>& c = joins[next_join++]) {
      if (segment_passes(c->direction, c->distance)) lens_paths.push_back(*c);
    }
    if (!lens_paths.empty()) {
      ++stats->joins_passed;
      const CameraConnection& segment = lens_paths.front();
      const double cos_light = std::abs(double(dot(segment.direction, y0.si.geometric_normal)));
      for (const CameraConnection& c : lens_paths) {
        double w = 1;
        if (c.pdf_direction > 0) {
          JoinDensities j;
          j.qs_rev = to_area(c.pdf_direction, segment.camera_point, y0);
          w = mis_weight(light, no_camera_subpath, 1, 1, nullptr, j);
        }
        splats->push_back({c.raster, le * float(cos_light * c.weight / y0.pdf_fwd * w)});
      }
    }
  }

  // t = 1: light-subpath surface vertices joined to the camera through the lens.
  for (int s = 2; s <= s_max && s <= tr.max_depth; ++s) {
    const PathVertex& qs = light[size_t(s - 1)];
    if (!qs.connectible) continue;
    ++stats->joins;
    const std::optional<CameraConnection>& c = joins[next_join++];
    if (!c) continue;
    ++stats->joins_passed;
    if (!faces(qs, c->direction) || !tr.accel.camera_sees(qs.si, c->direction)) continue;
    const BsdfView view = view_from(tr.materials, qs, c->direction);
    const BsdfEval e = view.eval(qs.w_arrival);
    const Rgb value = qs.beta * e.f * float(std::abs(double(dot(c->direction, qs.si.geometric_normal))) * c->weight);
    if (is_black(value) ||
        !unoccluded(tr.accel, offset_ray_origin(qs.si.position, qs.si.geometric_normal, c->direction), c->direction,
                    c->distance, &stats->scene_rays, Visibility::TowardCamera))
      continue;
    double w = 1;
    // A ray the camera never draws: no camera subpath makes this path, the join counts alone.
    if (c->pdf_direction > 0) {
      JoinDensities j;
      j.qs_rev = to_area(c->pdf_direction, c->camera_point, qs);
      j.qs_minus_rev = to_area(e.pdf, qs, light[size_t(s - 2)]);
      w = mis_weight(light, no_camera_subpath, s, 1, nullptr, j);
    }
    splats->push_back({c->raster, value * float(w)});
  }
  if (side.highlight) ManifoldJoins::splat_highlight(*side.highlight, joins[next_join++], splats);
  LR_CHECK(next_join == joins.size());
}

Rgb trace_bidirectional(const BidirectionalTracer& tr, const CameraSample& camera_sample, const CameraRay& camera_ray,
                        const std::optional<Hit>& first_hit, Sampler& camera_sampler, const LightSubpath& side,
                        double wavelength_nm, BidirectionalScratch& scratch, LightPathStats* stats) {
  std::vector<PathVertex>& camera = scratch.camera;
  const std::vector<PathVertex>& light = side.vertices;
  const size_t max_camera = size_t(tr.max_depth) + 1;

  // The camera subpath.
  camera.clear();
  PathVertex z0;
  z0.kind = Kind::Camera;
  z0.si.position = tr.camera.camera_point(camera_ray);
  camera.push_back(z0);
  const Ray3f ray{camera_ray.origin, camera_ray.direction};
  // The camera's density of its ray's direction, toward the point it hits (a ray that
  // escapes ends at the environment, which no join reaches, so its density never counts).
  double pdf_sa = 1, pdf_sa_against_light_join = 1;
  if (first_hit)
    pdf_sa = tr.camera.pdf_direction_of_sample(camera_sample, camera_ray, z0.si.position,
                                               ray.origin + ray.direction * first_hit->t, wavelength_nm,
                                               &pdf_sa_against_light_join);
  random_walk(tr, camera_sampler, ray, first_hit, Rgb{1, 1, 1}, pdf_sa, false, max_camera, camera, &stats->scene_rays);
  if (camera.size() >= 2)
    camera[1].pdf_fwd_against_light_join = camera[1].kind == Kind::DistantLight
                                               ? camera[1].pdf_fwd
                                               : to_area(pdf_sa_against_light_join, camera[0], camera[1]);
  scratch.light_samples.clear();
  for (size_t i = 1; i < camera.size(); ++i)
    for (int k = 0; k < 3; ++k) scratch.light_samples.push_back(camera_sampler.get_2d());

  Rgb radiance{0, 0, 0};
  const int s_max = int(light.size()), t_max = int(camera.size());

  for (int t = 2; t <= t_max; ++t) {
    const PathVertex& pt = camera[size_t(t - 1)];
    const PathVertex& pt_minus = camera[size_t(t - 2)];
    // s = 0: the camera subpath found a light.
    if (t - 1 <= tr.max_depth && (pt.kind == Kind::DistantLight || tr.materials.is_emissive(pt.si.material))) {
      PathVertex as_light;
      Rgb le{0, 0, 0};
      if (pt.kind == Kind::DistantLight) {
        le = tr.lights.eval_environment(pt.w_arrival);
        as_light = pt;
      } else if (tr.materials.is_emissive(pt.si.material)) {
        le = tr.lights.emitted_at_hit(pt.si.instance, pt.si.triangle, pt.si.uv, pt.w_arrival);
        if (const std::optional<LightOrigin> o =
                tr.lights.origin_at_hit(pt.si.instance, pt.si.triangle, pt.si.position)) {
          as_light.kind = Kind::AreaLight;
          as_light.origin = *o;
          as_light.si.position = pt.si.position;
          as_light.si.geometric_normal = o->normal;
        } else {
          le = {0, 0, 0};
        }
      }
      if (!is_black(le)) {
        JoinDensities j;
        j.pt_rev = light_origin_pdf(tr.lights, as_light);
        if (t >= 3) j.pt_minus_rev = light_pdf_toward(tr.lights, as_light, pt_minus);
        double w = mis_weight(light, camera, 0, t, nullptr, j);
        if (tr.manifold && as_light.kind == Kind::AreaLight) {
          // The manifold joins make some of these paths too (render/manifold_joins.h). They
          // check the emission toward the chain, so the light point carries its radiance.
          LightOrigin y = as_light.origin;
          y.radiance = le;
          ManifoldJoins::Chain kind;
          // camera -> a specular chain -> the light: the highlights.
          if (t >= 3 && t - 2 <= ManifoldJoins::kMaxChainVertices &&
              is_chain(camera, 1, t - 2, pt.si.position, &kind)) {
            Vec3f x[ManifoldJoins::kMaxChainVertices];
            uint32_t instances[ManifoldJoins::kMaxChainVertices];
            for (int i = 0; i < t - 2; ++i)
              x[i] = camera[size_t(i + 1)].si.position, instances[i] = camera[size_t(i + 1)].si.instance;
            w *= tr.manifold->camera_weight(camera[0].si.position, kind,
                                            std::span<const uint32_t>(instances, size_t(t - 2)),
                                            std::span<const Vec3f>(x, size_t(t - 2)), y, wavelength_nm);
          }
          // ... -> z -> a specular chain -> the light: the caustics.
          w *= camera_caustic_keep(tr, camera, t, y);
        }
        radiance += pt.beta * le * float(w);
      }
    }
    if (pt.kind != Kind::Surface || !pt.connectible) continue;
    const BsdfView pt_view = arrival_view(pt);

    // s = 1: a light vertex drawn for pt.
    if (t <= tr.max_depth) {
      const Vec2f* u = &scratch.light_samples[size_t(3 * (t - 2))];
      PathVertex y0;
      Rgb contribution{0, 0, 0};
      Vec3f w;  // unit, from pt toward the light
      float distance = 0;
      BsdfEval e_pt;  // pt's BSDF toward the light: f for the contribution, the pdf for the weight
      if (tr.lights.picks_distant(u[0].x)) {
        if (const std::optional<DistantLightRay> d = tr.lights.sample_distant(u[0].x, u[1], u[2])) {
          y0.kind = Kind::DistantLight;
          y0.w_arrival = w = -d->direction;
          y0.delta_light = d->delta_direction;
          y0.pdf_fwd = d->pdf_direction;
          distance = std::numeric_limits<float>::infinity();
          if (faces(pt, w)) {
            // L / pdf_direction: the ray's beta is L / (pdf_direction pdf_disk).
            const Rgb l_over_pdf = d->beta * tr.lights.pdf_distant_position();
            e_pt = pt_view.eval(w);
            contribution = pt.beta * e_pt.f * l_over_pdf * std::abs(pt.frame.to_local(w).z);
          }
        }
      } else if (const std::optional<LightOrigin> o = tr.lights.sample_origin(u[0].x, u[1])) {
        const bool area = o->punctual == nullptr;
        y0.kind = area ? Kind::AreaLight : Kind::PointLight;
        y0.delta_light = !area;
        y0.origin = *o;
        y0.si.position = o->position;
        y0.si.geometric_normal = o->normal;
        y0.pdf_fwd = o->pdf;
        const Vec3f d = o->position - pt.si.position;
        distance = length(d);
        if (distance > 0) {
          w = d / distance;
          const Rgb le = tr.lights.emitted_from(*o, -w, distance);
          const double cos_l = area ? std::abs(double(dot(o->normal, w))) : 1.0;
          if (faces(pt, w) && !is_black(le)) {
            e_pt = pt_view.eval(w);
            contribution = pt.beta * e_pt.f * le *
                           float(std::abs(double(pt.frame.to_local(w).z)) * cos_l /
                                 (double(distance) * double(distance) * double(o->pdf)));
          }
        }
      }
      if (!is_black(contribution)) {
        Rgb sigma;
        if (medium_toward(tr.materials, pt, w, &sigma)) contribution *= transmittance(sigma, distance);
        if (unoccluded(tr.accel, offset_ray_origin(pt.si.position, pt.si.geometric_normal, w), w, distance,
                       &stats->scene_rays)) {
          JoinDensities j;
          j.qs_rev = to_area(e_pt.pdf, pt, y0);
          j.pt_rev = light_pdf_toward(tr.lights, y0, pt);
          if (t >= 3) j.pt_minus_rev = to_area(view_from(tr.materials, pt, w).eval(pt.w_arrival).pdf, pt, pt_minus);
          radiance += contribution * float(mis_weight(light, camera, 1, t, &y0, j));
        }
      }
    }

    // Caustic joins from pt through a specular chain to the s = 1 strategy's light point.
    if (tr.manifold && t < tr.max_depth && !pt.in_medium && seen_through_delta_only(camera, t - 1)) {
      const Vec2f* u = &scratch.light_samples[size_t(3 * (t - 2))];
      if (!tr.lights.picks_distant(u[0].x))
        if (const std::optional<LightOrigin> o = tr.lights.sample_origin(u[0].x, u[1]))
          // u[0].y: the light pick reads only u[0].x, and area lights leave it free.
          radiance += tr.manifold->join_caustics(pt.si, pt.w_arrival, pt.frame, pt.at_arrival, pt.beta, *o,
                                                 tr.max_depth - t, u[0].y);
    }

    // s >= 2: a light-subpath surface vertex joined to pt by a shadow ray.
    for (int s = 2; s <= s_max && s + t - 1 <= tr.max_depth; ++s) {
      const PathVertex& qs = light[size_t(s - 1)];
      if (!qs.connectible) continue;
      const Vec3f d = qs.si.position - pt.si.position;
      const float distance = length(d);
      if (!(distance > 0)) continue;
      const Vec3f w = d / distance;  // from pt toward qs
      if (!faces(pt, w) || !faces(qs, -w)) continue;
      const BsdfEval e_pt = pt_view.eval(w);
      if (is_black(e_pt.f)) continue;
      const BsdfView qs_view = view_from(tr.materials, qs, -w);
      const BsdfEval e_qs = qs_view.eval(qs.w_arrival);
      if (is_black(e_qs.f)) continue;
      Rgb contribution = qs.beta * e_qs.f * pt.beta * e_pt.f *
                         float(std::abs(double(dot(qs.si.geometric_normal, w))) *
                               std::abs(double(pt.frame.to_local(w).z)) / (double(distance) * double(distance)));
      Rgb sigma;
      if (medium_toward(tr.materials, pt, w, &sigma)) contribution *= transmittance(sigma, distance);
      if (is_black(contribution) || !unoccluded(tr.accel, offset_ray_origin(pt.si.position, pt.si.geometric_normal, w),
                                                w, distance, &stats->scene_rays))
        continue;
      JoinDensities j;
      j.qs_rev = to_area(e_pt.pdf, pt, qs);
      j.pt_rev = to_area(arrival_view(qs).eval(-w).pdf, qs, pt);
      if (t >= 3) j.pt_minus_rev = to_area(view_from(tr.materials, pt, w).eval(pt.w_arrival).pdf, pt, pt_minus);
      j.qs_minus_rev = to_area(e_qs.pdf, qs, light[size_t(s - 2)]);
      radiance += contribution * float(mis_weight(light, camera, s, t, nullptr, j));
    }
  }
  return radiance;
}

}  // namespace lr
