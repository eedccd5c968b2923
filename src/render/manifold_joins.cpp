#include "render/manifold_joins.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "render/manifold.h"

namespace lr {

namespace {

// Shadow rays stop this fraction short of their far end (as bdpt.cpp's).
constexpr float kShadowRayShortening = 1e-4f;
// The camera's reflection point and the solver's count as one where they lie this close,
// relative to the object's radius (two reflections on one object lie far apart).
constexpr double kSamePointTolerance = 1e-3;

// The seed of the reflection point on a specular object for light point y: where the object
// meets the ray toward its centre along the bisector of the directions from the centre to y
// and to the eye (a sphere's reflection point lies near it). nullopt where that ray meets
// another object first. Depends on y and the object only.
std::optional<ChainVertex> reflection_seed(const Accel& accel, Vec3d centre, double radius, uint32_t instance, Vec3d eye,
                                           Vec3d y) {
  const Vec3d to_y = y - centre, to_eye = eye - centre;
  const Vec3d bisector = to_y / length(to_y) + to_eye / length(to_eye);
  const double len = length(bisector);
  if (!(len > 1e-6)) return std::nullopt;
  const Vec3d b = bisector / len;
  const Ray3f ray{vec_cast<float>(centre + b * (2 * radius)), vec_cast<float>(-b), 0.0f, float(2 * radius)};
  const std::optional<Hit> hit = accel.intersect(ray);
  if (!hit || hit->instance != instance) return std::nullopt;
  return chain_vertex_at(accel.scene(), *hit, 1, 1, true);
}

}  // namespace

ManifoldJoins::ManifoldJoins(const Accel& accel, const MaterialTable& materials, const LightSet& lights,
                             const CameraImportance& camera, Vec3f eye)
    : m_accel(accel), m_materials(materials), m_lights(lights), m_camera(camera), m_eye(vec_cast<double>(eye)) {
  const Scene& scene = accel.scene();
  for (size_t i = 0; i < scene.instances.size(); ++i) {
    const MeshInstance& inst = scene.instances[i];
    const Mesh& mesh = scene.meshes[size_t(inst.mesh)];
    if (mesh.indices.empty() || materials.material(mesh.material).roughness > kDeltaRoughness) continue;
    Vec3d lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
    for (const Vec3f& p : mesh.positions) {
      const Vec3d w = inst.world_from_object.apply_point(vec_cast<double>(p));
      lo = min(lo, w), hi = max(hi, w);
    }
    const Vec3d centre = (lo + hi) * 0.5;
    double radius = 0;
    for (const Vec3f& p : mesh.positions)
      radius = std::max(radius, length(inst.world_from_object.apply_point(vec_cast<double>(p)) - centre));
    const Material& material = materials.material(mesh.material);
    const bool refracts = materials.is_volume_boundary(mesh.material) && material.transmission > 0;
    m_objects.push_back({uint32_t(i), centre, radius, refracts, material.ior});
  }
}

const ManifoldJoins::SpecularObject* ManifoldJoins::object_of(uint32_t instance) const {
  for (const SpecularObject& o : m_objects)
    if (o.instance == instance) return &o;
  return nullptr;
}

void ManifoldJoins::join_reflections(const LightOrigin& y, Vec2d u, double wavelength_nm,
                                     std::vector<FilmSplat>* splats, LightPathStats* stats) const {
  if (y.punctual || !(y.pdf > 0)) return;
  const Vec3d yd = vec_cast<double>(y.position);
  for (const SpecularObject& object : m_objects) {
    const std::optional<ChainVertex> seed = reflection_seed(m_accel, object.centre, object.radius, object.instance, m_eye, yd);
    if (!seed) continue;
    const std::optional<CameraImportance::FrontPlaneDraw> draw = m_camera.draw_front_point(vec_cast<float>(seed->position()), u);
    if (!draw) continue;
    const Vec3d p = vec_cast<double>(draw->point);
    ChainVertex chain[1] = {*seed};
    if (!solve_specular_chain(m_accel, p, yd, chain)) continue;
    const Vec3d x = chain[0].position();
    // p sees x: the ray from p meets the object there first.
    const Vec3d px = x - p;
    const double r_px = length(px);
    const Ray3f to_x{draw->point, vec_cast<float>(px / r_px)};
    ++stats->scene_rays;
    const std::optional<Hit> hit = m_accel.intersect(to_x);
    if (!hit || hit->instance != object.instance || !(std::abs(double(hit->t) - r_px) < kSamePointTolerance * object.radius))
      continue;
    const SurfaceInteraction si = m_accel.interaction(to_x, *hit);
    const Framef frame = Framef::from_normal(si.shading_normal);
    const DeltaLobes lobe = delta_lobes(prepare_bsdf(m_materials.bsdf_at(si), frame.to_local(-to_x.direction)), false);
    if (!(lobe.probability > 0)) continue;
    // y sees x, and the light leaves y toward x.
    const Vec3d xy = yd - x;
    const double r_xy = length(xy);
    const Vec3f w_xy = vec_cast<float>(xy / r_xy);
    const Rgb le = m_lights.emitted_from(y, -w_xy, float(r_xy));
    if (max_component(le) <= 0) continue;
    ++stats->scene_rays;
    if (m_accel.occluded(Ray3f{offset_ray_origin(si.position, si.geometric_normal, w_xy), w_xy, 0.0f,
                               float(r_xy) * (1.0f - kShadowRayShortening)}))
      continue;
    const double d = chain_solid_angle_per_area(p, yd, vec_cast<double>(y.normal), chain);
    const std::optional<CameraConnection> c = m_camera.connect_through(vec_cast<float>(x), draw->point, draw->pdf_per_mm2, wavelength_nm);
    if (!c || !(d > 0) || !std::isfinite(d)) continue;
    // The camera's s = 0 density over this one's (header): p_camera cos θ_p / pdf_p is
    // the connection's pdf_direction.
    const double ratio = c->pdf_direction * double(lobe.probability) * d / double(y.pdf);
    const double w = 1.0 / (1.0 + ratio * ratio);
    const Rgb value = le * lobe.value * float(d * r_px * r_px * c->weight / double(y.pdf) * w);
    if (is_finite(value)) splats->push_back({c->raster, value});
  }
}

void ManifoldJoins::join_light_point(const LightOrigin& y, Vec2d u, double wavelength_nm,
                                     std::vector<FilmSplat>* splats, LightPathStats* stats) const {
  if (y.punctual || !(y.pdf > 0)) return;
  const std::optional<CameraConnection> c = m_camera.connect(y.position, u, wavelength_nm);
  if (!c) return;
  const Rgb le = m_lights.emitted_from(y, c->direction, c->distance);
  if (max_component(le) <= 0) return;
  ++stats->scene_rays;
  if (m_accel.occluded(Ray3f{offset_ray_origin(y.position, y.normal, c->direction), c->direction, 0.0f,
                             c->distance * (1.0f - kShadowRayShortening)}))
    return;
  const double cos_y = std::abs(double(dot(y.normal, c->direction)));
  const double d = cos_y / (double(c->distance) * double(c->distance));
  const double ratio = c->pdf_direction * d / double(y.pdf);
  const double w = 1.0 / (1.0 + ratio * ratio);
  const Rgb value = le * float(cos_y * c->weight / double(y.pdf) * w);
  if (is_finite(value)) splats->push_back({c->raster, value});
}

double ManifoldJoins::camera_light_weight(Vec3f z0, const LightOrigin& y, double wavelength_nm) const {
  if (y.punctual || !(y.pdf > 0)) return 1.0;
  const double pdf_direction = m_camera.pdf_direction(z0, y.position, wavelength_nm);
  if (!std::isfinite(pdf_direction)) return 1.0;  // connect never draws z0 for y
  const Vec3f to_camera = z0 - y.position;
  const double r2 = double(length_squared(to_camera));
  const double d = std::abs(double(dot(y.normal, to_camera))) / (std::sqrt(r2) * r2);
  const double ratio = pdf_direction * d / double(y.pdf);
  return ratio * ratio / (1.0 + ratio * ratio);
}

double ManifoldJoins::camera_weight(Vec3f z0, const SurfaceInteraction& x, const BsdfAtWo& at_x, const LightOrigin& y,
                                    double wavelength_nm) const {
  const SpecularObject* object = object_of(x.instance);
  if (!object || y.punctual || !(y.pdf > 0)) return 1.0;
  const Vec3d yd = vec_cast<double>(y.position), p = vec_cast<double>(z0);
  const std::optional<ChainVertex> seed = reflection_seed(m_accel, object->centre, object->radius, object->instance, m_eye, yd);
  if (!seed) return 1.0;
  const double pdf_p = m_camera.front_point_pdf(vec_cast<float>(seed->position()), z0);
  if (!(pdf_p > 0)) return 1.0;
  ChainVertex chain[1] = {*seed};
  if (!solve_specular_chain(m_accel, p, yd, chain)) return 1.0;
  const Vec3d solved = chain[0].position();
  if (!(length(solved - vec_cast<double>(x.position)) < kSamePointTolerance * object->radius)) return 1.0;
  const DeltaLobes lobe = delta_lobes(at_x, false);
  const double d = chain_solid_angle_per_area(p, yd, vec_cast<double>(y.normal), chain);
  const std::optional<CameraConnection> c = m_camera.connect_through(vec_cast<float>(solved), z0, pdf_p, wavelength_nm);
  if (!c || !(d > 0) || !std::isfinite(d) || !(lobe.probability > 0)) return 1.0;
  const double ratio = c->pdf_direction * double(lobe.probability) * d / double(y.pdf);
  return ratio * ratio / (1.0 + ratio * ratio);
}

std::optional<ManifoldJoins::Caustic> ManifoldJoins::trace_caustic(const SurfaceInteraction& z, Vec3f w_camera,
                                                                    const LightOrigin& y, const SpecularObject& object,
                                                                    Chain kind) const {
  const Vec3d zd = vec_cast<double>(z.position), yd = vec_cast<double>(y.position);
  // A refraction's straight seed line must cross the bounding sphere (a quick refusal, a
  // function of z, y and the object as the rest is).
  if (kind == Chain::Refraction) {
    const Vec3d line = yd - zd;
    const double along = std::clamp(dot(object.centre - zd, line) / dot(line, line), 0.0, 1.0);
    if (!(length(zd + line * along - object.centre) < object.radius)) return std::nullopt;
  }
  Caustic c;
  if (kind == Chain::Reflection) {
    const std::optional<ChainVertex> seed = reflection_seed(m_accel, object.centre, object.radius, object.instance, zd, yd);
    if (!seed) return std::nullopt;
    c.chain[0] = *seed;
    c.vertices = 1;
  } else {
    if (!object.refracts) return std::nullopt;
    // Where the straight line from z toward y enters the object and leaves it.
    const Vec3f toward = normalize(y.position - z.position);
    const Ray3f in_ray{offset_ray_origin(z.position, z.geometric_normal, toward), toward};
    const std::optional<Hit> in = m_accel.intersect(in_ray);
    if (!in || in->instance != object.instance) return std::nullopt;
    const SurfaceInteraction si_in = m_accel.interaction(in_ray, *in);
    if (!si_in.front_face) return std::nullopt;
    const Ray3f out_ray{offset_ray_origin(si_in.position, si_in.geometric_normal, toward), toward};
    const std::optional<Hit> out = m_accel.intersect(out_ray);
    if (!out || out->instance != object.instance) return std::nullopt;
    c.chain[0] = chain_vertex_at(m_accel.scene(), *in, 1, object.ior, false);
    c.chain[1] = chain_vertex_at(m_accel.scene(), *out, object.ior, 1, false);
    c.vertices = 2;
  }
  const std::span<ChainVertex> chain(c.chain, size_t(c.vertices));
  if (!solve_specular_chain(m_accel, zd, yd, chain)) return std::nullopt;
  // z reflects toward the chain: its first vertex on the camera's side of z.
  const Vec3d ng = vec_cast<double>(z.geometric_normal);
  if (!(dot(vec_cast<double>(w_camera), ng) * dot(chain[0].position() - zd, ng) > 0)) return std::nullopt;
  // Each segment meets the next vertex first; the last one reaches y.
  c.throughput = {1, 1, 1};
  c.p_lobes = 1;
  Vec3f from = z.position, from_normal = z.geometric_normal;
  for (int i = 0; i < c.vertices; ++i) {
    const Vec3d x = chain[size_t(i)].position();
    const Vec3d seg = x - vec_cast<double>(from);
    const double len = length(seg);
    const Vec3f w = vec_cast<float>(seg / len);
    if (i == 0) c.w_first = w;
    const Ray3f ray{offset_ray_origin(from, from_normal, w), w};
    const std::optional<Hit> hit = m_accel.intersect(ray);
    if (!hit || hit->instance != object.instance ||
        !(std::abs(double(length(vec_cast<float>(x) - ray.origin)) - double(hit->t)) < kSamePointTolerance * object.radius))
      return std::nullopt;
    const SurfaceInteraction si = m_accel.interaction(ray, *hit);
    const Framef frame = Framef::from_normal(si.shading_normal);
    const DeltaLobes lobe = delta_lobes(prepare_bsdf(m_materials.bsdf_at(si), frame.to_local(-w)), kind == Chain::Refraction);
    if (!(lobe.probability > 0)) return std::nullopt;
    c.throughput *= lobe.value;
    c.p_lobes *= double(lobe.probability);
    if (i == 1) {  // inside the glass from the first vertex to the second
      const Rgb sigma = m_materials.absorption(si.material);
      for (int ch = 0; ch < 3; ++ch)
        if (sigma[ch] > 0) c.throughput[ch] *= std::exp(-sigma[ch] * float(len));
    }
    from = si.position, from_normal = si.geometric_normal;
  }
  const Vec3d last = chain[size_t(c.vertices - 1)].position();
  const double r = length(yd - last);
  const Vec3f w_y = vec_cast<float>((yd - last) / r);
  // The last vertex leaves toward y on the side of the normal facing its arrival (reflection),
  // or through it (refraction): offset_ray_origin picks the side w_y is on.
  c.le = m_lights.emitted_from(y, -w_y, float(r));
  if (max_component(c.le) <= 0) return std::nullopt;
  if (m_accel.occluded(Ray3f{offset_ray_origin(from, from_normal, w_y), w_y, 0.0f, float(r) * (1.0f - kShadowRayShortening)}))
    return std::nullopt;
  c.d = chain_solid_angle_per_area(zd, yd, vec_cast<double>(y.normal), chain);
  if (!(c.d > 0) || !std::isfinite(c.d)) return std::nullopt;
  return c;
}

Rgb ManifoldJoins::join_caustics(const SurfaceInteraction& z, Vec3f w_camera, const Framef& frame, const BsdfAtWo& at,
                                 Rgb beta, const LightOrigin& y, int max_chain) const {
  Rgb sum{0, 0, 0};
  if (y.punctual || !(y.pdf > 0) || max_chain < 1) return sum;
  for (const SpecularObject& object : m_objects)
    for (const Chain kind : {Chain::Reflection, Chain::Refraction}) {
      if ((kind == Chain::Refraction && (!object.refracts || max_chain < 2))) continue;
      const std::optional<Caustic> c = trace_caustic(z, w_camera, y, object, kind);
      if (!c) continue;
      const Vec3f wi = frame.to_local(c->w_first);
      const BsdfEval e = eval_bsdf(at, wi);
      if (max_component(e.f) <= 0) continue;
      const double ratio = double(e.pdf) * c->d * c->p_lobes / double(y.pdf);
      const double share = 1.0 / (1.0 + ratio * ratio);
      const Rgb value = beta * e.f * c->throughput * c->le * float(std::abs(double(wi.z)) * c->d / double(y.pdf) * share);
      if (is_finite(value)) sum += value;
    }
  return sum;
}

double ManifoldJoins::caustic_share(const SurfaceInteraction& z, bool z_in_medium, Vec3f w_camera, double pdf_z,
                                    const LightOrigin& y, uint32_t instance, Chain kind, std::span<const Vec3f> x) const {
  const SpecularObject* object = object_of(instance);
  if (!object || z_in_medium || y.punctual || !(y.pdf > 0) || x.empty()) return 0.0;
  const std::optional<Caustic> c = trace_caustic(z, w_camera, y, *object, kind);
  if (!c || size_t(c->vertices) != x.size()) return 0.0;
  for (size_t i = 0; i < x.size(); ++i)
    if (!(length(c->chain[i].position() - vec_cast<double>(x[i])) < kSamePointTolerance * object->radius)) return 0.0;
  const double ratio = pdf_z * c->d * c->p_lobes / double(y.pdf);
  return 1.0 / (1.0 + ratio * ratio);
}

}  // namespace lr
