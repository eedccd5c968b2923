#include "camera/camera_importance.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <numbers>

#include "core/error.h"
#include "core/rng.h"
#include "core/sampling.h"

namespace lr {

namespace {

constexpr double kMmPerM = 1e3;
// The front cap's axial range is found from this many sampled heights (a sphere's or a
// conic's sag is monotonic, so its ends are exact), widened by a margin for aspheres.
constexpr int kCapSamples = 256;
constexpr double kCapMarginMm = 1e-3;

// The density (1/mm^2) of a thin lens's point drawn uniformly on its disk; a lens of radius 0
// is a pinhole, whose one point has density 1 (CameraImportance::draw_front_point).
double thin_lens_point_pdf_per_mm2(const ThinLensCamera& c) {
  const double r_mm = c.aperture_radius_m * kMmPerM;
  return r_mm > 0 ? 1.0 / (std::numbers::pi * r_mm * r_mm) : 1.0;
}

// Raster position of a film point (mm, lens frame): the inverse of film_point_mm.
Vec2d raster_from_film_point(const FilmGeometry& film, Vec2d p_mm) {
  const double sx = -p_mm.x / film.width_mm(), sy = -p_mm.y / film.height_mm();
  return {(sx + 0.5) * film.width_px, (0.5 - sy) * film.height_px};
}

// Raster position of a camera-space direction d (d.z < 0) under the pinhole projection
// (d = (2 s_x tan_w, 2 s_y tan_h, -1) up to scale).
Vec2d raster_from_direction(const FilmGeometry& film, double tan_w, double tan_h, Vec3d d) {
  const double sx = (d.x / -d.z) / (2.0 * tan_w), sy = (d.y / -d.z) / (2.0 * tan_h);
  return {(sx + 0.5) * film.width_px, (0.5 - sy) * film.height_px};
}

double raster_area(const FilmGeometry& film) { return double(film.width_px) * double(film.height_px); }

// Raster area (px^2) per unit solid angle of a pinhole-like projection at angle θ from the
// axis: (u, v) = (x / -z, y / -z) has du dv = dω / cos^3 θ, and the raster is linear in it.
double raster_area_per_sr(const FilmGeometry& film, double tan_w, double tan_h, double cos_theta) {
  return raster_area(film) / (4.0 * tan_w * tan_h * cos_theta * cos_theta * cos_theta);
}

// The key of a join's reflect-or-refract choices: a hash of its own coordinates (as the
// camera's, camera.cpp), so the light path's sampler dimensions stay as they are.
uint64_t reflection_key_at(Vec3d y_mm, Vec2d u, double wavelength_nm) {
  uint64_t key = 0x11947'f1a2eULL;
  for (double v : {y_mm.x, y_mm.y, y_mm.z, u.x, u.y, wavelength_nm}) key = hash_combine(key, std::bit_cast<uint64_t>(v));
  return key;
}

// The share of joins drawn from the enclosing disk when the lens reflects.
constexpr double kGhostEnclosingShare = 0.5;

}  // namespace

// With lens reflections on, light that reflects inside the lens enters where the sequential
// entrance-pupil bounds found none, so the point is drawn from a one-sample mixture: the
// enclosing disk (which every line that meets the front cap crosses) with probability
// kGhostEnclosingShare, else the bounds' region, with the mixture's density.
std::optional<CameraImportance::FrontPlanePoint> CameraImportance::sample_with_ghosts(Vec3d y, double enclosing,
                                                                                     Vec2d u) const {
  std::optional<FrontPlaneRegion> bounds;
  if (m_entrance) bounds = m_entrance->region_for(y, enclosing);
  const double share = bounds ? kGhostEnclosingShare : 1.0;
  Vec2d q;
  if (u.x < share) {
    q = concentric_sample_disk({u.x / share, u.y}) * enclosing;
  } else {
    const std::optional<Vec2d> in_bounds = bounds->sample({(u.x - share) / (1.0 - share), u.y});
    if (!in_bounds) return std::nullopt;
    q = *in_bounds;
  }
  const double pdf = ghost_join_pdf(y, enclosing, q);
  if (!(pdf > 0)) return std::nullopt;
  return FrontPlanePoint{q, pdf};
}

double CameraImportance::ghost_join_pdf(Vec3d y, double enclosing, Vec2d q) const {
  std::optional<FrontPlaneRegion> bounds;
  if (m_entrance) bounds = m_entrance->region_for(y, enclosing);
  const double share = bounds ? kGhostEnclosingShare : 1.0;
  double pdf = share * FrontPlaneRegion::of(FrontPlaneDisk{{0, 0}, enclosing}).pdf_per_mm2(q);
  if (bounds) pdf += (1.0 - share) * bounds->pdf_per_mm2(q);
  return pdf;
}

void add_entrance_pupil_bounds(RealisticCamera& camera) {
  camera.entrance.reset();
  const CameraImportance importance(camera);  // builds them for the front plane it finds
  camera.entrance = importance.entrance_bounds();
}

CameraImportance::CameraImportance(const Camera& camera, bool entrance_tables) : m_camera(camera) {
  const Mat4& world_from_camera = std::visit([](const auto& c) -> const Mat4& { return c.world_from_camera; }, camera);
  m_camera_from_world = inverse_affine(world_from_camera);
  if (const auto* r = std::get_if<RealisticCamera>(&camera)) {
    const LensSystem::Surface& front = r->lens->surfaces().front();
    double sag_min = 0, sag_max = 0;
    for (int i = 0; i <= kCapSamples; ++i) {
      const double s = front.shape.sag_toward_film_mm(front.aperture_radius_mm * i / kCapSamples);
      sag_min = std::min(sag_min, s), sag_max = std::max(sag_max, s);
    }
    m_front_plane_z_mm = front.vertex_z_mm - sag_min + kCapMarginMm;
    m_front_z_min_mm = front.vertex_z_mm - sag_max - kCapMarginMm;
    m_front_radius_mm = front.aperture_radius_mm;
    m_film_area_mm2 = r->film.width_mm() * r->film.height_mm();
    m_pixel_area_mm2 = m_film_area_mm2 / (double(r->film.width_px) * double(r->film.height_px));
    if (r->lens->reflections().max_reflections == 2) m_ghost_paths = r->lens->two_reflection_paths_from_scene();
    // Joins need only the lines that land on the film (its circumscribed circle).
    const double film_radius_mm = 0.5 * std::hypot(r->film.width_mm(), r->film.height_mm());
    if (entrance_tables)
      m_entrance = r->entrance && r->entrance->film_radius_mm() == film_radius_mm
                       ? r->entrance
                       : std::make_shared<const EntrancePupilBounds>(r->lens->sequential(), m_front_plane_z_mm,
                                                                     m_front_radius_mm, film_radius_mm);
  }
}

std::optional<CameraConnection> CameraImportance::connect(Vec3f point, Vec2d u, double wavelength_nm) const {
  const Vec3d p_camera = m_camera_from_world.apply_point(vec_cast<double>(point));
  if (const auto* c = std::get_if<PinholeCamera>(&m_camera)) return connect_pinhole(*c, p_camera);
  if (const auto* c = std::get_if<ThinLensCamera>(&m_camera)) return connect_thin_lens(*c, p_camera, u);
  return connect_realistic(std::get<RealisticCamera>(m_camera), p_camera, u, wavelength_nm);
}

std::optional<CameraConnection> CameraImportance::finish(const Mat4& world_from_camera, Vec3d p_camera, Vec3d q_camera,
                                                         Vec2d raster, int width, int height, double weight,
                                                         double pdf_direction) const {
  if (!(raster.x >= 0 && raster.x < width && raster.y >= 0 && raster.y < height) || !(weight > 0) ||
      !std::isfinite(weight))
    return std::nullopt;
  const Vec3d p = world_from_camera.apply_point(p_camera), q = world_from_camera.apply_point(q_camera);
  const Vec3d to_camera = q - p;
  const double distance = length(to_camera);
  if (!(distance > 0)) return std::nullopt;
  return CameraConnection{raster, vec_cast<float>(q), vec_cast<float>(to_camera / distance), float(distance), weight,
                          pdf_direction};
}

std::optional<CameraConnection> CameraImportance::connect_pinhole(const PinholeCamera& c, Vec3d p) const {
  if (!(p.z < 0)) return std::nullopt;
  const double r2 = dot(p, p), cos_theta = -p.z / std::sqrt(r2);
  const Vec2d raster = raster_from_direction(c.film, c.tan_half_width, c.tan_half_height, p);
  const double per_sr = raster_area_per_sr(c.film, c.tan_half_width, c.tan_half_height, cos_theta);
  return finish(c.world_from_camera, p, {0, 0, 0}, raster, c.film.width_px, c.film.height_px, per_sr / r2,
                per_sr / raster_area(c.film));
}

std::optional<CameraConnection> CameraImportance::connect_thin_lens(const ThinLensCamera& c, Vec3d p, Vec2d u) const {
  const Vec2d disk = concentric_sample_disk(u) * c.aperture_radius_m;
  return connect_thin_lens_through(c, p, {disk.x, disk.y, 0.0});
}

std::optional<CameraConnection> CameraImportance::connect_thin_lens_through(const ThinLensCamera& c, Vec3d p,
                                                                            Vec3d lens_point) const {
  const Vec3d ray = p - lens_point;  // the camera ray from the lens point toward the scene point
  if (!(ray.z < 0)) return std::nullopt;
  const double r2 = dot(ray, ray), cos_theta = -ray.z / std::sqrt(r2);
  // Every camera ray from one raster position meets that position's pinhole ray on the plane
  // of focus (z = -focus): the raster position is the pinhole projection of the crossing.
  Vec3d through = ray;
  if (std::isfinite(c.focus_distance_m)) through = lens_point + ray * (c.focus_distance_m / -ray.z);
  const Vec2d raster = raster_from_direction(c.film, c.tan_half_width, c.tan_half_height, through);
  const double per_sr = raster_area_per_sr(c.film, c.tan_half_width, c.tan_half_height, cos_theta);
  return finish(c.world_from_camera, p, lens_point, raster, c.film.width_px, c.film.height_px, per_sr / r2,
                per_sr / raster_area(c.film));
}

double CameraImportance::enclosing_radius_mm(Vec3d y) const {
  // Lines from y that meet the front cap (height <= a, z in [z_min, z_plane]) cross the
  // plane z_plane at p = y + t (s - y), t = (y_z - z_plane) / (y_z - s_z) in [t_min, 1], so
  // |p_r| <= t a + (1 - t) |y_r| <= a + (1 - t_min) max(0, |y_r| - a): a disk that holds
  // every line that can pass.
  const double t_min = (y.z - m_front_plane_z_mm) / (y.z - m_front_z_min_mm);
  const double y_r = std::sqrt(y.x * y.x + y.y * y.y);
  return m_front_radius_mm + (1.0 - t_min) * std::max(0.0, y_r - m_front_radius_mm);
}

std::optional<FrontPlaneRegion> CameraImportance::join_region(Vec3d y) const {
  if (!(y.z > m_front_plane_z_mm)) return std::nullopt;
  const double enclosing = enclosing_radius_mm(y);
  if (m_entrance) return m_entrance->region_for(y, enclosing);
  return FrontPlaneRegion::of(FrontPlaneDisk{{0, 0}, enclosing});
}

double CameraImportance::pdf_direction_realistic(const RealisticCamera& c, const LensRay& out, double cos_p,
                                                 double pdf_p_mm2, double wavelength_nm) const {
  // Where the ray crossed the rear-vertex plane (z = d) on its way to the film (z = 0).
  const double d = c.lens->rear_z_mm();
  const double t_rear = (d - out.origin.z) / out.direction.z, t_film = -out.origin.z / out.direction.z;
  const Vec2d rear{out.origin.x + t_rear * out.direction.x, out.origin.y + t_rear * out.direction.y};
  const Vec2d film{out.origin.x + t_film * out.direction.x, out.origin.y + t_film * out.direction.y};
  const double p_rear = rear_point_pdf(c, film, rear, wavelength_nm);
  const double cos_film = -out.direction.z / length(out.direction);
  return camera_density_per_etendue(c, p_rear, 1.0, cos_film) * cos_p / pdf_p_mm2;
}

double CameraImportance::camera_density_per_etendue(const RealisticCamera& c, double rear_pdf_mm2,
                                                    double film_path_probability, double cos_film) const {
  const double d = c.lens->rear_z_mm();
  const double c2 = cos_film * cos_film;
  return rear_pdf_mm2 * film_path_probability * d * d / (m_film_area_mm2 * c2 * c2);
}

double CameraImportance::pdf_direction_reflecting(const RealisticCamera& c, const LensRay& out,
                                                  const LensPath& lens_path, double cos_p, double pdf_p_mm2,
                                                  double wavelength_nm) const {
  const Vec3d toward_film = normalize(out.direction);
  const double t_film = -out.origin.z / toward_film.z;
  const Vec2d film{out.origin.x + t_film * toward_film.x, out.origin.y + t_film * toward_film.y};
  // The camera's ray for this path starts at the film point and must make the same choices
  // in the other order.
  double film_path_probability = 0;
  c.lens->trace_from_film_replaying({{film.x, film.y, 0.0}, -toward_film}, lens_path.reversed(), nullptr,
                                    wavelength_nm, &film_path_probability);
  return pdf_direction_with_film_choices(c, out, film_path_probability, cos_p, pdf_p_mm2, wavelength_nm);
}

double CameraImportance::pdf_direction_with_film_choices(const RealisticCamera& c, const LensRay& out,
                                                         double film_path_probability, double cos_p, double pdf_p_mm2,
                                                         double wavelength_nm) const {
  if (!(film_path_probability > 0)) return 0.0;
  const double d = c.lens->rear_z_mm();
  const Vec3d toward_film = normalize(out.direction);
  const double t_rear = (d - out.origin.z) / toward_film.z, t_film = -out.origin.z / toward_film.z;
  const Vec2d rear{out.origin.x + t_rear * toward_film.x, out.origin.y + t_rear * toward_film.y};
  const Vec2d film{out.origin.x + t_film * toward_film.x, out.origin.y + t_film * toward_film.y};
  const double p_rear = rear_point_pdf(c, film, rear, wavelength_nm);
  return camera_density_per_etendue(c, p_rear, film_path_probability, -toward_film.z) * cos_p / pdf_p_mm2;
}

void CameraImportance::connect_along_every_ghost(Vec3f point, Vec2d u, double wavelength_nm,
                                                 const std::function<bool(Vec3f, float)>& segment_passes,
                                                 std::vector<CameraConnection>* out) const {
  out->clear();
  const RealisticCamera& c = std::get<RealisticCamera>(m_camera);
  const Vec3d p_camera = m_camera_from_world.apply_point(vec_cast<double>(point));
  const Vec3d y{p_camera.x * kMmPerM, p_camera.y * kMmPerM, -p_camera.z * kMmPerM};
  if (!(y.z > m_front_plane_z_mm)) return;
  const std::optional<FrontPlanePoint> g = sample_with_ghosts(y, enclosing_radius_mm(y), u);
  if (!g) return;
  const Vec3d p{g->point_mm.x, g->point_mm.y, m_front_plane_z_mm};
  const Vec3d toward_film = normalize(p - y);
  const double trace_nm = c.spectral ? wavelength_nm : kWavelengthD_nm;
  const Vec3d d_mm = p - y;
  const double r2_m2 = dot(d_mm, d_mm) / (kMmPerM * kMmPerM);
  const double cos_p = -toward_film.z;
  const Vec3d p_cam{p.x / kMmPerM, p.y / kMmPerM, -p.z / kMmPerM};
  {
    const Vec3d to_camera = c.world_from_camera.apply_point(p_cam) - c.world_from_camera.apply_point(p_camera);
    const double distance = length(to_camera);
    if (!(distance > 0) || !segment_passes(vec_cast<float>(to_camera / distance), float(distance))) return;
  }
  const auto along = [&](std::array<int, 2> reflect_at) {
    LensRay leaving;
    double film_path_probability = 0;
    const ReflectingTraceOutcome traced =
        c.lens->trace_ghost_from_scene({y, toward_film}, reflect_at, &leaving, trace_nm, &film_path_probability);
    if (!traced.passed() || !(leaving.direction.z < 0)) return;
    const double t_film = -leaving.origin.z / leaving.direction.z;
    const Vec2d film_point{leaving.origin.x + t_film * leaving.direction.x, leaving.origin.y + t_film * leaving.direction.y};
    // Each path's exact share of the light (traced.trace.transmission) over the front-plane
    // density: no path is drawn.
    const double weight = traced.trace.transmission * cos_p / (g->pdf_per_mm2 * r2_m2 * m_pixel_area_mm2);
    const double pdf_direction =
        pdf_direction_with_film_choices(c, leaving, film_path_probability, cos_p, g->pdf_per_mm2, trace_nm);
    if (const std::optional<CameraConnection> join =
            finish(c.world_from_camera, p_camera, p_cam, raster_from_film_point(c.film, film_point), c.film.width_px,
                   c.film.height_px, weight, pdf_direction))
      out->push_back(*join);
  };
  along({-1, -1});
  for (const std::array<int, 2>& ghost : m_ghost_paths) along(ghost);
}

std::optional<CameraConnection> CameraImportance::connect_realistic(const RealisticCamera& c, Vec3d p_camera, Vec2d u,
                                                                    double wavelength_nm) const {
  // Lens frame: mm, +z toward the scene (camera space's z flipped).
  const Vec3d y{p_camera.x * kMmPerM, p_camera.y * kMmPerM, -p_camera.z * kMmPerM};
  Vec2d q;
  double pdf_mm2;
  const double trace_nm = c.spectral ? wavelength_nm : kWavelengthD_nm;
  if (c.lens->reflects()) {
    // Ghost light passes outside the sequential bounds: sample_with_ghosts.
    if (!(y.z > m_front_plane_z_mm)) return std::nullopt;
    const std::optional<FrontPlanePoint> g = sample_with_ghosts(y, enclosing_radius_mm(y), u);
    if (!g) return std::nullopt;
    q = g->point_mm, pdf_mm2 = g->pdf_per_mm2;
  } else {
    const std::optional<FrontPlaneRegion> region = join_region(y);
    if (!region) return std::nullopt;
    const std::optional<Vec2d> in_region = region->sample(u);
    if (!in_region) return std::nullopt;
    q = *in_region;
    pdf_mm2 = 1.0 / region->area_mm2;
  }
  const Vec3d p{q.x, q.y, m_front_plane_z_mm};
  const Vec3d toward_film = normalize(p - y);
  LensRay out;
  TraceOutcome traced;
  LensPath lens_path;
  if (c.lens->reflects()) {
    ReflectionStream stream{reflection_key_at(y, u, trace_nm)};
    traced = c.lens->trace_from_scene_reflecting({y, toward_film}, stream, &out, nullptr, trace_nm, &lens_path).trace;
  } else {
    traced = c.lens->trace_from_scene({y, toward_film}, &out, nullptr, trace_nm);
  }
  if (!traced.passed() || !(out.direction.z < 0)) return std::nullopt;
  const double cos_p = -toward_film.z;
  const double pdf_direction =
      c.lens->reflects()
          ? pdf_direction_reflecting(c, out, lens_path, cos_p, pdf_mm2 * lens_path.choice_probability, trace_nm)
          : pdf_direction_realistic(c, out, cos_p, pdf_mm2, trace_nm);
  return finish_realistic(c, p_camera, y, p, cos_p, out, traced.transmission, pdf_mm2, pdf_direction);
}

std::optional<CameraConnection> CameraImportance::finish_realistic(const RealisticCamera& c, Vec3d p_camera, Vec3d y,
                                                                   Vec3d p, double cos_p, const LensRay& out,
                                                                   double transmission, double pdf_mm2,
                                                                   double pdf_direction) const {
  const double t_film = -out.origin.z / out.direction.z;
  const Vec2d film_point{out.origin.x + t_film * out.direction.x, out.origin.y + t_film * out.direction.y};
  const Vec2d raster = raster_from_film_point(c.film, film_point);
  const Vec3d d_mm = p - y;
  const double r2_m2 = dot(d_mm, d_mm) / (kMmPerM * kMmPerM);
  const double weight = transmission * cos_p / (pdf_mm2 * r2_m2 * m_pixel_area_mm2);
  const Vec3d p_cam{p.x / kMmPerM, p.y / kMmPerM, -p.z / kMmPerM};
  return finish(c.world_from_camera, p_camera, p_cam, raster, c.film.width_px, c.film.height_px, weight,
                pdf_direction);
}

void CameraImportance::connect_batch(std::span<const JoinRequest> requests,
                                     std::span<std::optional<CameraConnection>> out) const {
  const auto* c = std::get_if<RealisticCamera>(&m_camera);
  const auto one_by_one = [&](const JoinRequest& r) {
    return r.front_pdf_per_mm2 > 0 ? connect_through(r.point, r.front_point, r.front_pdf_per_mm2, r.wavelength_nm)
                                   : connect(r.point, r.u, r.wavelength_nm);
  };
  if (!c || c->lens->reflects()) {
    for (size_t i = 0; i < requests.size(); ++i) out[i] = one_by_one(requests[i]);
    return;
  }
  // connect_realistic and connect_through in three steps: each join's front-plane point
  // (drawn as connect draws it, or given), the rays through the lens together, then each join
  // finished from its traced ray.
  struct Drawn {
    size_t request;
    Vec3d p_camera, y, p;
    double cos_p, pdf_mm2, wavelength_nm;
  };
  std::array<Drawn, LensRayBatch::kCapacity> drawn;
  LensRayBatch batch;
  batch.spectral = c->spectral;
  int n = 0;
  const auto trace_drawn = [&] {
    batch.count = n;
    c->lens->trace_from_scene_batch(batch);
    for (int j = 0; j < n; ++j) {
      const LensRay leaving = batch.ray(j);
      if (batch.fate[j] != RayFate::Passed || !(leaving.direction.z < 0)) continue;
      const Drawn& d = drawn[size_t(j)];
      out[d.request] = finish_realistic(*c, d.p_camera, d.y, d.p, d.cos_p, leaving, batch.transmission[j], d.pdf_mm2,
                                        pdf_direction_realistic(*c, leaving, d.cos_p, d.pdf_mm2, d.wavelength_nm));
    }
    n = 0;
  };
  for (size_t i = 0; i < requests.size(); ++i) {
    out[i].reset();
    const JoinRequest& r = requests[i];
    const Vec3d p_camera = m_camera_from_world.apply_point(vec_cast<double>(r.point));
    const Vec3d y{p_camera.x * kMmPerM, p_camera.y * kMmPerM, -p_camera.z * kMmPerM};
    Vec3d p;
    double pdf_mm2;
    if (r.front_pdf_per_mm2 > 0) {
      if (!(y.z > m_front_plane_z_mm)) continue;
      const Vec3d q_camera = m_camera_from_world.apply_point(vec_cast<double>(r.front_point));
      p = {q_camera.x * kMmPerM, q_camera.y * kMmPerM, m_front_plane_z_mm};
      pdf_mm2 = r.front_pdf_per_mm2;
    } else {
      const std::optional<FrontPlaneRegion> region = join_region(y);
      if (!region) continue;
      const std::optional<Vec2d> q = region->sample(r.u);
      if (!q) continue;
      p = {q->x, q->y, m_front_plane_z_mm};
      pdf_mm2 = 1.0 / region->area_mm2;
    }
    const double trace_nm = c->spectral ? r.wavelength_nm : kWavelengthD_nm;
    const Vec3d toward_film = normalize(p - y);
    drawn[size_t(n)] = {i, p_camera, y, p, -toward_film.z, pdf_mm2, trace_nm};
    batch.set(n, {y, toward_film});
    batch.wavelength_nm[n] = trace_nm;
    if (++n == LensRayBatch::kCapacity) trace_drawn();
  }
  if (n > 0) trace_drawn();
}

Vec3f CameraImportance::camera_point(const CameraRay& ray) const {
  const auto* r = std::get_if<RealisticCamera>(&m_camera);
  if (!r) return ray.origin;
  const Vec3d o = m_camera_from_world.apply_point(vec_cast<double>(ray.origin));
  const Vec3d v = m_camera_from_world.apply_vector(vec_cast<double>(ray.direction));
  // Camera space: the front plane is z = -z_plane (m); the ray leaves the cap toward -z.
  const double t = (-m_front_plane_z_mm / kMmPerM - o.z) / v.z;
  return vec_cast<float>(r->world_from_camera.apply_point(o + v * t));
}

double CameraImportance::pdf_direction(Vec3f camera_point, Vec3f scene_point, double wavelength_nm) const {
  const Vec3d y_camera = m_camera_from_world.apply_point(vec_cast<double>(scene_point));
  const Vec3d q_camera = m_camera_from_world.apply_point(vec_cast<double>(camera_point));
  const Vec3d ray = y_camera - q_camera;
  if (!(ray.z < 0)) return 0.0;
  const double cos_theta = -ray.z / length(ray);
  if (const auto* c = std::get_if<PinholeCamera>(&m_camera))
    return raster_area_per_sr(c->film, c->tan_half_width, c->tan_half_height, cos_theta) / raster_area(c->film);
  if (const auto* c = std::get_if<ThinLensCamera>(&m_camera))
    return raster_area_per_sr(c->film, c->tan_half_width, c->tan_half_height, cos_theta) / raster_area(c->film);
  const auto* r = &std::get<RealisticCamera>(m_camera);
  const Vec3d y{y_camera.x * kMmPerM, y_camera.y * kMmPerM, -y_camera.z * kMmPerM};
  const Vec3d p{q_camera.x * kMmPerM, q_camera.y * kMmPerM, m_front_plane_z_mm};
  const std::optional<FrontPlaneRegion> region = join_region(y);
  const double inf = std::numeric_limits<double>::infinity();
  if (!region || !region->contains({p.x, p.y})) return inf;
  const double pdf_mm2 = 1.0 / region->area_mm2;
  const Vec3d toward_film = normalize(p - y);
  LensRay out;
  const double trace_nm = r->spectral ? wavelength_nm : kWavelengthD_nm;
  // The camera's own ray retraced from the scene side: it passes but for rounding.
  const TraceOutcome traced = r->lens->trace_from_scene({y, toward_film}, &out, nullptr, trace_nm);
  if (!traced.passed() || !(out.direction.z < 0)) return inf;
  return pdf_direction_realistic(*r, out, -toward_film.z, pdf_mm2, trace_nm);
}

double CameraImportance::pdf_direction_of_film_ray(const CameraRay& ray, Vec3f camera_point, Vec3f scene_point) const {
  // The camera drew this ray: its density per unit étendue came with it (CameraRay), equal to
  // what pdf_direction finds by retracing it from the scene side, but for rounding
  // (Bdpt.TheCameraRayCarriesTheDensityThatItsRetraceFinds). Only connect's density of the
  // front-plane point is left to find.
  LR_CHECK(ray.pdf_per_etendue > 0);
  const Vec3d y_camera = m_camera_from_world.apply_point(vec_cast<double>(scene_point));
  const Vec3d q_camera = m_camera_from_world.apply_point(vec_cast<double>(camera_point));
  const Vec3d y{y_camera.x * kMmPerM, y_camera.y * kMmPerM, -y_camera.z * kMmPerM};
  const Vec3d p{q_camera.x * kMmPerM, q_camera.y * kMmPerM, m_front_plane_z_mm};
  const std::optional<FrontPlaneRegion> region = join_region(y);
  if (!region || !region->contains({p.x, p.y})) return std::numeric_limits<double>::infinity();
  const double pdf_mm2 = 1.0 / region->area_mm2;
  const double cos_p = -normalize(p - y).z;
  return ray.pdf_per_etendue * cos_p / pdf_mm2;
}

double CameraImportance::pdf_direction_of_sample(const CameraSample& sample, const CameraRay& ray, Vec3f camera_point,
                                                 Vec3f scene_point, double wavelength_nm,
                                                 double* pdf_against_every_ghost_join) const {
  const auto* r = std::get_if<RealisticCamera>(&m_camera);
  if (!r || !r->lens->reflects()) {
    const double pdf = r ? pdf_direction_of_film_ray(ray, camera_point, scene_point)
                         : pdf_direction(camera_point, scene_point, wavelength_nm);
    if (pdf_against_every_ghost_join) *pdf_against_every_ghost_join = pdf;
    return pdf;
  }
  const double inf = std::numeric_limits<double>::infinity();
  if (pdf_against_every_ghost_join) *pdf_against_every_ghost_join = inf;
  const double trace_nm = r->spectral ? wavelength_nm : kWavelengthD_nm;
  // The camera's ray again, with its path inside the lens (the renderer's batch tracer draws
  // the same choices).
  LensPath film_path;
  const std::optional<LensCameraRay> again =
      generate_lens_ray(*r, film_point_mm(*r, sample.raster), sample.lens, sample.wavelength_nm, &film_path);
  if (!again) return inf;
  const double p_camera = camera_density_per_etendue(*r, again->rear_pdf_per_mm2, film_path.choice_probability,
                                                     again->cos_theta);
  // connect's density of the same path: its front-plane point, then the scene -> film
  // choices along the path reversed.
  const Vec3d y_camera = m_camera_from_world.apply_point(vec_cast<double>(scene_point));
  const Vec3d q_camera = m_camera_from_world.apply_point(vec_cast<double>(camera_point));
  const Vec3d y{y_camera.x * kMmPerM, y_camera.y * kMmPerM, -y_camera.z * kMmPerM};
  const Vec3d p{q_camera.x * kMmPerM, q_camera.y * kMmPerM, m_front_plane_z_mm};
  if (!(y.z > m_front_plane_z_mm)) return inf;
  const double pdf_p = ghost_join_pdf(y, enclosing_radius_mm(y), {p.x, p.y});
  if (!(pdf_p > 0)) return inf;
  const Vec3d toward_film = normalize(p - y);
  if (pdf_against_every_ghost_join && traces_every_ghost()) *pdf_against_every_ghost_join = p_camera * -toward_film.z / pdf_p;
  double scene_path_probability = 0;
  r->lens->trace_from_scene_replaying({y, toward_film}, film_path.reversed(), nullptr, trace_nm,
                                      &scene_path_probability);
  const double pdf = scene_path_probability > 0 ? p_camera * -toward_film.z / (pdf_p * scene_path_probability) : inf;
  if (pdf_against_every_ghost_join && !traces_every_ghost()) *pdf_against_every_ghost_join = pdf;
  return pdf;
}

// ---- Joins through a specular chain ----

std::optional<CameraImportance::FrontPlaneDraw> CameraImportance::draw_front_point(Vec3f bounds_point, Vec2d u) const {
  // The pinhole: its one point, with a density of 1 that stands for the delta (the camera's
  // own rays start there too, so the weights' ratio of the two is 1 and the estimates carry
  // no density of it: connect_pinhole).
  if (const auto* c = std::get_if<PinholeCamera>(&m_camera))
    return FrontPlaneDraw{vec_cast<float>(c->world_from_camera.apply_point({0, 0, 0})), 1.0};
  // The thin lens: uniform on its disk, as the camera's rays and connect draw their lens point.
  if (const auto* c = std::get_if<ThinLensCamera>(&m_camera)) {
    const Vec2d disk = concentric_sample_disk(u) * c->aperture_radius_m;
    return FrontPlaneDraw{vec_cast<float>(c->world_from_camera.apply_point({disk.x, disk.y, 0.0})),
                          thin_lens_point_pdf_per_mm2(*c)};
  }
  const auto& r = std::get<RealisticCamera>(m_camera);
  if (r.lens->reflects()) return std::nullopt;
  const Vec3d b = m_camera_from_world.apply_point(vec_cast<double>(bounds_point));
  const std::optional<FrontPlaneRegion> region = join_region({b.x * kMmPerM, b.y * kMmPerM, -b.z * kMmPerM});
  if (!region) return std::nullopt;
  const std::optional<Vec2d> q = region->sample(u);
  if (!q) return std::nullopt;
  const Vec3d p_cam{q->x / kMmPerM, q->y / kMmPerM, -m_front_plane_z_mm / kMmPerM};
  return FrontPlaneDraw{vec_cast<float>(r.world_from_camera.apply_point(p_cam)), 1.0 / region->area_mm2};
}

double CameraImportance::front_point_pdf(Vec3f bounds_point, Vec3f front_point) const {
  // The pinhole's camera vertex is the pinhole (draw_front_point's density of 1).
  if (std::holds_alternative<PinholeCamera>(m_camera)) return 1.0;
  const Vec3d q = m_camera_from_world.apply_point(vec_cast<double>(front_point));
  if (const auto* c = std::get_if<ThinLensCamera>(&m_camera)) {
    // (A lens point of the camera's rays lies on the disk but for rounding; at the rim the
    // camera's strategy then counts alone, on a set of measure zero.)
    const double r = c->aperture_radius_m;
    return !(r > 0) || q.x * q.x + q.y * q.y <= r * r ? thin_lens_point_pdf_per_mm2(*c) : 0.0;
  }
  const auto& r = std::get<RealisticCamera>(m_camera);
  if (r.lens->reflects()) return 0.0;
  const Vec3d b = m_camera_from_world.apply_point(vec_cast<double>(bounds_point));
  const std::optional<FrontPlaneRegion> region = join_region({b.x * kMmPerM, b.y * kMmPerM, -b.z * kMmPerM});
  if (!region) return 0.0;
  return region->pdf_per_mm2({q.x * kMmPerM, q.y * kMmPerM});
}

std::optional<CameraConnection> CameraImportance::connect_through(Vec3f point, Vec3f front_point, double pdf_per_mm2,
                                                                  double wavelength_nm) const {
  if (!(pdf_per_mm2 > 0)) return std::nullopt;
  const Vec3d p_camera = m_camera_from_world.apply_point(vec_cast<double>(point));
  if (const auto* c = std::get_if<PinholeCamera>(&m_camera)) return connect_pinhole(*c, p_camera);
  const Vec3d q_camera = m_camera_from_world.apply_point(vec_cast<double>(front_point));
  if (const auto* c = std::get_if<ThinLensCamera>(&m_camera))
    return connect_thin_lens_through(*c, p_camera, {q_camera.x, q_camera.y, 0.0});  // snapped onto the lens plane
  const auto* c = &std::get<RealisticCamera>(m_camera);
  if (c->lens->reflects()) return std::nullopt;
  // Lens frame: mm, +z toward the scene; the front point snapped onto the plane.
  const Vec3d y{p_camera.x * kMmPerM, p_camera.y * kMmPerM, -p_camera.z * kMmPerM};
  if (!(y.z > m_front_plane_z_mm)) return std::nullopt;
  const Vec3d p{q_camera.x * kMmPerM, q_camera.y * kMmPerM, m_front_plane_z_mm};
  const double trace_nm = c->spectral ? wavelength_nm : kWavelengthD_nm;
  const Vec3d toward_film = normalize(p - y);
  LensRay out;
  const TraceOutcome traced = c->lens->trace_from_scene({y, toward_film}, &out, nullptr, trace_nm);
  if (!traced.passed() || !(out.direction.z < 0)) return std::nullopt;
  const double cos_p = -toward_film.z;
  return finish_realistic(*c, p_camera, y, p, cos_p, out, traced.transmission, pdf_per_mm2,
                          pdf_direction_realistic(*c, out, cos_p, pdf_per_mm2, trace_nm));
}

}  // namespace lr
