#include "camera/camera.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <numbers>

#include "core/error.h"
#include "core/rng.h"
#include "core/sampling.h"
#include "pupils/exit_pupil.h"

namespace lr {

namespace {

constexpr double m_per_mm = 1e-3;

// Raster position -> image-plane coordinates in [-1/2, 1/2]^2 with +x right and +y up.
Vec2d centred_image_coordinates(const FilmGeometry& film, Vec2d raster) {
  return {raster.x / double(film.width_px) - 0.5, 0.5 - raster.y / double(film.height_px)};
}

// The lens frame (mm, +z toward the scene, film centre at the origin) and camera space
// (m, looking down -Z, +X right, +Y up, film centre at the origin) share x and y; only z
// flips. The lens is rotationally symmetric, so this mirror leaves the optics unchanged.
// film_point_mm with the film's size computed once.
Vec2d film_point_from_raster(const FilmGeometry& film, double width_mm, double height_mm, Vec2d raster) {
  const Vec2d s = centred_image_coordinates(film, raster);
  // The lens forms an inverted image: the scene's right/up lands at film -x/-y.
  return {-s.x * width_mm, -s.y * height_mm};
}

Vec3d camera_point_from_lens(Vec3d p_mm) { return {p_mm.x * m_per_mm, p_mm.y * m_per_mm, -p_mm.z * m_per_mm}; }
Vec3d camera_vector_from_lens(Vec3d v) { return {v.x, v.y, -v.z}; }

CameraRay to_world(const Mat4& world_from_camera, Vec3d origin_camera, Vec3d direction_camera, double weight,
                   double pdf_per_etendue = 0) {
  const Vec3d o = world_from_camera.apply_point(origin_camera);
  const Vec3d d = normalize(world_from_camera.apply_vector(direction_camera));
  return {vec_cast<float>(o), vec_cast<float>(d), float(weight), pdf_per_etendue};
}

// CameraRay::pdf_per_etendue, p_film p_rear d^2 / cos^4 θ, from the ray's irradiance_weight
// before the iris mask (cos^4 θ / (d^2 p_rear)) and p_film = 1 / A_film.
double film_ray_pdf_per_etendue(double unmasked_weight, double film_area_mm2) {
  return 1.0 / (unmasked_weight * film_area_mm2);
}

std::optional<CameraRay> generate(const PinholeCamera& camera, const CameraSample& sample) {
  const Vec2d s = centred_image_coordinates(camera.film, sample.raster);
  const Vec3d d{2.0 * s.x * camera.tan_half_width, 2.0 * s.y * camera.tan_half_height, -1.0};
  return to_world(camera.world_from_camera, {0, 0, 0}, d, 1.0);
}

std::optional<CameraRay> generate(const ThinLensCamera& camera, const CameraSample& sample) {
  const Vec2d s = centred_image_coordinates(camera.film, sample.raster);
  const Vec3d pinhole_dir{2.0 * s.x * camera.tan_half_width, 2.0 * s.y * camera.tan_half_height, -1.0};
  const Vec2d disk = concentric_sample_disk(sample.lens) * camera.aperture_radius_m;
  const Vec3d lens_point{disk.x, disk.y, 0.0};
  // Every ray from one film point meets the pinhole ray at the plane of focus (z = -focus);
  // focused at infinity, the rays stay parallel to it.
  Vec3d d = pinhole_dir;
  if (std::isfinite(camera.focus_distance_m)) d = pinhole_dir * camera.focus_distance_m - lens_point;
  return to_world(camera.world_from_camera, lens_point, d, 1.0);
}

std::optional<CameraRay> generate(const RealisticCamera& camera, const CameraSample& sample) {
  const auto lens_ray = generate_lens_ray(camera, film_point_mm(camera, sample.raster), sample.lens, sample.wavelength_nm);
  if (!lens_ray) return std::nullopt;
  return to_world(camera.world_from_camera, camera_point_from_lens(lens_ray->ray.origin),
                  camera_vector_from_lens(lens_ray->ray.direction), lens_ray->weight,
                  film_ray_pdf_per_etendue(
                      irradiance_weight(lens_ray->cos_theta, camera.lens->rear_z_mm(), lens_ray->rear_pdf_per_mm2),
                      camera.film.width_mm() * camera.film.height_mm()));
}

// The exit-pupil tables for a camera sample's wavelength.
const ExitPupilSampler& pupil_for(const RealisticCamera& camera, double wavelength_nm) {
  if (camera.pupil_bands.empty()) return *camera.pupil;
  return *camera.pupil_bands[size_t(pupil_band_of(camera.spectral ? wavelength_nm : kWavelengthD_nm))];
}

void check_pupil_tables(const RealisticCamera& camera) {
  // The tables hold for the film distance and stop they were built for.
  if (camera.sampling != LensSampling::ExitPupil) return;
  LR_CHECK(camera.pupil != nullptr || int(camera.pupil_bands.size()) == kPupilWavelengthBands);
  for (int band = 0; band < (camera.pupil_bands.empty() ? 1 : kPupilWavelengthBands); ++band) {
    const ExitPupilSampler& p = pupil_for(camera, pupil_band_edge_nm(band));
    LR_CHECK(p.film_distance_mm() == camera.lens->film_distance_mm() && p.stop_diameter_mm() == camera.lens->stop_diameter_mm());
  }
}

struct RearPoint {
  Vec2d point_mm;      // on the rear-vertex plane
  double pdf_per_mm2;  // its density
};
// The rear-plane point for a film point with the camera's LensSampling; nullopt when no
// light reaches the film point. Exit-pupil tables cover film radii up to the half-diagonal
// they were built for; a film point beyond (a film larger than the pupil's) falls back to
// the rear disk.
//
// With lens reflections on, the exit pupil cannot aim ghost rays (a ray that reflects inside
// the lens passes where the sequential tables found no light), so the point is drawn from a
// one-sample mixture (Veach 1997 §9.2.4): the rear disk, which every ray into the lens
// crosses, with probability kGhostRearShare, else the pupil, with the mixture's density;
// ghosts come from the rear-disk share, and the sequential image loses at most that share of
// its samples.
constexpr double kGhostRearShare = 0.5;
std::optional<RearPoint> sample_rear_point(const RealisticCamera& camera, Vec2d film_point, Vec2d lens_sample,
                                          double wavelength_nm) {
  // Not the clear aperture itself: see rear_sampling_radius_mm (exit_pupil.h).
  const auto rear_radius = [&] {
    return rear_sampling_radius_mm(*camera.lens, std::sqrt(film_point.x * film_point.x + film_point.y * film_point.y));
  };
  if (camera.sampling == LensSampling::ExitPupil && pupil_for(camera, wavelength_nm).covers(film_point)) {
    const ExitPupilSampler& pupil = pupil_for(camera, wavelength_nm);
    if (camera.lens->reflects()) {
      const double r = rear_radius(), rear_pdf = 1.0 / (std::numbers::pi * r * r);
      Vec2d point;
      if (lens_sample.x < kGhostRearShare) {
        point = concentric_sample_disk({lens_sample.x / kGhostRearShare, lens_sample.y}) * r;
      } else {
        const auto s = pupil.sample(film_point, {(lens_sample.x - kGhostRearShare) / (1.0 - kGhostRearShare), lens_sample.y});
        if (!s) return std::nullopt;
        point = s->point_mm;
      }
      const bool in_rear_disk = point.x * point.x + point.y * point.y <= r * r;
      const double pdf = (1.0 - kGhostRearShare) * pupil.pdf(film_point, point) + (in_rear_disk ? kGhostRearShare * rear_pdf : 0.0);
      return RearPoint{point, pdf};
    }
    const auto s = pupil.sample(film_point, lens_sample);
    if (!s) return std::nullopt;
    return RearPoint{s->point_mm, s->pdf_per_mm2};
  }
  const double r = rear_radius();
  return RearPoint{concentric_sample_disk(lens_sample) * r, 1.0 / (std::numbers::pi * r * r)};
}

// The density of sample_rear_point's draw at rear_point.
double rear_point_pdf_of(const RealisticCamera& camera, Vec2d film_point, Vec2d rear_point, double wavelength_nm) {
  const double r = rear_sampling_radius_mm(*camera.lens, std::sqrt(film_point.x * film_point.x + film_point.y * film_point.y));
  const double rear_pdf =
      rear_point.x * rear_point.x + rear_point.y * rear_point.y <= r * r ? 1.0 / (std::numbers::pi * r * r) : 0.0;
  if (camera.sampling == LensSampling::ExitPupil && pupil_for(camera, wavelength_nm).covers(film_point)) {
    const double pupil_pdf = pupil_for(camera, wavelength_nm).pdf(film_point, rear_point);
    if (camera.lens->reflects()) return (1.0 - kGhostRearShare) * pupil_pdf + kGhostRearShare * rear_pdf;
    return pupil_pdf;
  }
  return rear_pdf;
}

// The key of a camera sample's reflect-or-refract choices (LensSystem, ReflectionStream): a
// hash of the sample's own coordinates, so that the sampler's dimensions stay those of the
// lens without reflections, and the scalar and batch paths draw the same choices.
uint64_t reflection_key(Vec2d film_point, Vec2d lens_sample, double wavelength_nm) {
  uint64_t key = 0x5eed'f1a2eULL;
  for (double v : {film_point.x, film_point.y, lens_sample.x, lens_sample.y, wavelength_nm})
    key = hash_combine(key, std::bit_cast<uint64_t>(v));
  return key;
}

Vec3d film_to_rear_direction(Vec2d film_point, Vec2d rear_point, double rear_z_mm) {
  return normalize(Vec3d{rear_point.x - film_point.x, rear_point.y - film_point.y, rear_z_mm});
}

// Structure-of-arrays steps of generate_batch that the compiler vectorises (sqrt and divide
// per ray; each ray waits on nothing but its own numbers), as trace_from_film_batch does.
struct RearPointBatch {
  alignas(64) double film_x[kCameraRayBatch], film_y[kCameraRayBatch];
  alignas(64) double rear_x[kCameraRayBatch], rear_y[kCameraRayBatch];
  alignas(64) double pdf_per_mm2[kCameraRayBatch], cos_theta[kCameraRayBatch];
};

// Film point -> rear-plane point rays (film_to_rear_direction) into the lens batch.
__attribute__((target_clones("avx512f", "avx2", "default")))
void set_film_rays(RearPointBatch& p, double rear_z_mm, LensRayBatch& batch) {
  for (int j = 0; j < batch.count; ++j) {
    const double dx = p.rear_x[j] - p.film_x[j], dy = p.rear_y[j] - p.film_y[j], dz = rear_z_mm;
    const double inv_len = 1.0 / std::sqrt(dx * dx + dy * dy + dz * dz);
    batch.ox[j] = p.film_x[j], batch.oy[j] = p.film_y[j], batch.oz[j] = 0.0;
    batch.dx[j] = dx * inv_len, batch.dy[j] = dy * inv_len, batch.dz[j] = dz * inv_len;
    p.cos_theta[j] = dz * inv_len;
  }
}

// The traced rays, lens frame -> world (camera_point_from_lens, camera_vector_from_lens,
// to_world), in place; weights from irradiance_weight (times the iris mask's transmission)
// into weight[], the densities film_ray_pdf_per_etendue into pdf_per_etendue[].
__attribute__((target_clones("avx512f", "avx2", "default")))
void lens_batch_to_world(const Mat4& world_from_camera, const RearPointBatch& p, double rear_z_mm, double film_area_mm2,
                         LensRayBatch& b, double* weight, double* pdf_per_etendue) {
  const auto& m = world_from_camera.m;
  for (int j = 0; j < b.count; ++j) {
    const double px = b.ox[j] * m_per_mm, py = b.oy[j] * m_per_mm, pz = -b.oz[j] * m_per_mm;
    const double vx = b.dx[j], vy = b.dy[j], vz = -b.dz[j];
    b.ox[j] = m[0][0] * px + m[0][1] * py + m[0][2] * pz + m[0][3];
    b.oy[j] = m[1][0] * px + m[1][1] * py + m[1][2] * pz + m[1][3];
    b.oz[j] = m[2][0] * px + m[2][1] * py + m[2][2] * pz + m[2][3];
    const double wx = m[0][0] * vx + m[0][1] * vy + m[0][2] * vz;
    const double wy = m[1][0] * vx + m[1][1] * vy + m[1][2] * vz;
    const double wz = m[2][0] * vx + m[2][1] * vy + m[2][2] * vz;
    const double inv_len = 1.0 / std::sqrt(wx * wx + wy * wy + wz * wz);
    b.dx[j] = wx * inv_len, b.dy[j] = wy * inv_len, b.dz[j] = wz * inv_len;
    const double unmasked = irradiance_weight(p.cos_theta[j], rear_z_mm, p.pdf_per_mm2[j]);
    weight[j] = unmasked * b.transmission[j];
    pdf_per_etendue[j] = film_ray_pdf_per_etendue(unmasked, film_area_mm2);
  }
}

void generate_batch(const RealisticCamera& camera, std::span<const CameraSample> samples,
                    std::span<std::optional<CameraRay>> rays) {
  const LensSystem& lens = *camera.lens;
  check_pupil_tables(camera);
  const double d = lens.rear_z_mm();
  const double film_w = camera.film.width_mm(), film_h = camera.film.height_mm();
  LensRayBatch batch;
  RearPointBatch points;
  int slot[kCameraRayBatch];
  alignas(64) double weight[kCameraRayBatch], pdf_per_etendue[kCameraRayBatch];
  for (size_t first = 0; first < samples.size(); first += kCameraRayBatch) {
    const int count = int(std::min<size_t>(kCameraRayBatch, samples.size() - first));
    int n = 0;
    for (int i = 0; i < count; ++i) {
      const CameraSample& sample = samples[first + size_t(i)];
      rays[first + size_t(i)].reset();
      const Vec2d film_point = film_point_from_raster(camera.film, film_w, film_h, sample.raster);
      const auto rear = sample_rear_point(camera, film_point, sample.lens, sample.wavelength_nm);
      if (!rear) continue;
      points.film_x[n] = film_point.x, points.film_y[n] = film_point.y;
      points.rear_x[n] = rear->point_mm.x, points.rear_y[n] = rear->point_mm.y;
      points.pdf_per_mm2[n] = rear->pdf_per_mm2;
      batch.wavelength_nm[n] = sample.wavelength_nm;
      if (lens.reflects()) batch.reflection_key[n] = reflection_key(film_point, sample.lens, sample.wavelength_nm);
      slot[n] = i;
      ++n;
    }
    batch.count = n;
    batch.spectral = camera.spectral;
    set_film_rays(points, d, batch);
    lens.trace_from_film_batch(batch);
    lens_batch_to_world(camera.world_from_camera, points, d, film_w * film_h, batch, weight, pdf_per_etendue);
    for (int j = 0; j < n; ++j)
      if (batch.fate[j] == RayFate::Passed)
        rays[first + size_t(slot[j])] = CameraRay{{float(batch.ox[j]), float(batch.oy[j]), float(batch.oz[j])},
                                                  {float(batch.dx[j]), float(batch.dy[j]), float(batch.dz[j])},
                                                  float(weight[j]), pdf_per_etendue[j]};
  }
}

template <class C>
void generate_batch(const C& camera, std::span<const CameraSample> samples, std::span<std::optional<CameraRay>> rays) {
  for (size_t i = 0; i < samples.size(); ++i) rays[i] = generate(camera, samples[i]);
}

}  // namespace

double FilmGeometry::width_mm() const {
  const double aspect = double(height_px) / double(width_px);
  return std::sqrt(diagonal_mm * diagonal_mm / (1.0 + aspect * aspect));
}

double FilmGeometry::height_mm() const { return width_mm() * double(height_px) / double(width_px); }

Vec2d film_point_mm(const RealisticCamera& camera, Vec2d raster) {
  return film_point_from_raster(camera.film, camera.film.width_mm(), camera.film.height_mm(), raster);
}

std::optional<LensCameraRay> generate_lens_ray(const RealisticCamera& camera, Vec2d film_point, Vec2d lens_sample,
                                               double wavelength_nm, LensPath* lens_path) {
  const LensSystem& lens = *camera.lens;
  check_pupil_tables(camera);
  const auto rear = sample_rear_point(camera, film_point, lens_sample, wavelength_nm);
  if (!rear) return std::nullopt;
  const double d = lens.rear_z_mm();
  const Vec3d direction = film_to_rear_direction(film_point, rear->point_mm, d);
  LensRay out;
  const double trace_nm = camera.spectral ? wavelength_nm : kWavelengthD_nm;
  const LensRay in{{film_point.x, film_point.y, 0.0}, direction};
  TraceOutcome traced;
  if (lens.reflects()) {
    ReflectionStream stream{reflection_key(film_point, lens_sample, wavelength_nm)};
    traced = lens.trace_from_film_reflecting(in, stream, &out, nullptr, trace_nm, lens_path).trace;
  } else {
    traced = lens.trace_from_film(in, &out, nullptr, trace_nm);
  }
  if (!traced.passed()) return std::nullopt;
  // Kolb et al. 1995 eq. 4 with x' on the rear-vertex plane: the exact cos(theta)
  // cos(theta') / |x' - x|^2 integrand equals cos^4(theta) / d^2 there (irradiance_weight),
  // times the iris mask's transmission where the ray crossed the stop.
  return LensCameraRay{out, irradiance_weight(direction.z, d, rear->pdf_per_mm2) * traced.transmission, rear->point_mm,
                       rear->pdf_per_mm2, direction.z};
}

double rear_point_pdf(const RealisticCamera& camera, Vec2d film_point, Vec2d rear_point, double wavelength_nm) {
  return rear_point_pdf_of(camera, film_point, rear_point, wavelength_nm);
}

std::optional<CameraRay> generate_ray(const Camera& camera, const CameraSample& sample) {
  return std::visit([&](const auto& c) { return generate(c, sample); }, camera);
}

bool camera_is_spectral(const Camera& camera) {
  const auto* realistic = std::get_if<RealisticCamera>(&camera);
  return realistic != nullptr && realistic->spectral;
}

void generate_rays_batch(const Camera& camera, std::span<const CameraSample> samples,
                         std::span<std::optional<CameraRay>> rays) {
  LR_CHECK(samples.size() == rays.size());
  std::visit([&](const auto& c) { generate_batch(c, samples, rays); }, camera);
}

}  // namespace lr
