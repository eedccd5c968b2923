#include "camera/defocus_spot.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "core/sampling.h"

namespace lr {

namespace {

// Point k of kRays on Vogel's sunflower spiral over the unit disk: radius sqrt((k + 1/2) / N),
// angle k times the golden angle. Uniform in area like a grid, but without a grid's rings
// and rows, so that the share of points inside a region is not quantised by how the
// region's edge falls between them (the spot's second moment comes out within a percent).
Vec2d vogel_spiral_point(int k) {
  const double golden_angle = std::numbers::pi * (3.0 - std::sqrt(5.0));
  const double r = std::sqrt((k + 0.5) / DefocusSpot::kRays), phi = k * golden_angle;
  return {r * std::cos(phi), r * std::sin(phi)};
}

constexpr double kMmPerM = 1e3;
// The front cap's axial range, as camera_importance.cpp finds it: sampled heights (a
// sphere's or conic's sag is monotonic) widened by a margin for aspheres.
constexpr int kCapSamples = 256;
constexpr double kCapMarginMm = 1e-3;
constexpr int kMinLandings = 3;

}  // namespace

DefocusSpot::DefocusSpot(const RealisticCamera& camera)
    : m_camera(camera), m_camera_from_world(inverse_affine(camera.world_from_camera)) {
  const LensSystem::Surface& front = camera.lens->surfaces().front();
  double sag_min = 0, sag_max = 0;
  for (int i = 0; i <= kCapSamples; ++i) {
    const double s = front.shape.sag_toward_film_mm(front.aperture_radius_mm * i / kCapSamples);
    sag_min = std::min(sag_min, s), sag_max = std::max(sag_max, s);
  }
  m_front_plane_z_mm = front.vertex_z_mm - sag_min + kCapMarginMm;
  m_front_z_min_mm = front.vertex_z_mm - sag_max - kCapMarginMm;
  m_front_radius_mm = front.aperture_radius_mm;
  // The whole spot, wherever on the film plane it lands: bounds not limited to the film.
  m_entrance = camera.entrance && std::isinf(camera.entrance->film_radius_mm())
                   ? camera.entrance
                   : std::make_shared<const EntrancePupilBounds>(*camera.lens, m_front_plane_z_mm, m_front_radius_mm);
}

std::optional<double> DefocusSpot::diameter_mm(Vec3f point) const {
  const Vec3d p_camera = m_camera_from_world.apply_point(vec_cast<double>(point));
  // Lens frame: mm, +z toward the scene.
  const Vec3d y{p_camera.x * kMmPerM, p_camera.y * kMmPerM, -p_camera.z * kMmPerM};
  if (!(y.z > m_front_plane_z_mm)) return std::nullopt;
  // The disk of the front plane that holds every line from y through the front cap
  // (camera_importance.cpp connect_realistic), narrowed by the entrance-pupil bounds.
  const double t_min = (y.z - m_front_plane_z_mm) / (y.z - m_front_z_min_mm);
  const double y_r = std::sqrt(y.x * y.x + y.y * y.y);
  const double enclosing = m_front_radius_mm + (1.0 - t_min) * std::max(0.0, y_r - m_front_radius_mm);
  const std::optional<FrontPlaneDisk> disk = m_entrance->disk_for(y, enclosing);
  if (!disk) return std::nullopt;
  // Two spirals: the first over the bounds' disk finds where the bundle passes the front
  // plane, the second, over the disk around those points widened by two point spacings (the
  // first may miss a rim of that width), measures the spot. A loose bounds disk would
  // otherwise leave few of the first spiral's rays to measure with.
  FrontPlaneDisk bundle = *disk;
  double n = 0, sx = 0, sy = 0, sxx = 0, syy = 0;
  for (int stage = 0; stage < 2; ++stage) {
    n = sx = sy = sxx = syy = 0;
    double qx = 0, qy = 0;
    std::array<Vec2d, kRays> passed;
    for (int k = 0; k < kRays; ++k) {
      const Vec2d q = bundle.centre_mm + vogel_spiral_point(k) * bundle.radius_mm;
      const Vec3d toward_film = normalize(Vec3d{q.x, q.y, m_front_plane_z_mm} - y);
      LensRay out;
      if (!m_camera.lens->trace_from_scene({y, toward_film}, &out, nullptr, kWavelengthD_nm).passed() ||
          !(out.direction.z < 0))
        continue;
      const double t_film = -out.origin.z / out.direction.z;
      const double x = out.origin.x + t_film * out.direction.x, yy = out.origin.y + t_film * out.direction.y;
      passed[size_t(n)] = q;
      n += 1, sx += x, sy += yy, sxx += x * x, syy += yy * yy, qx += q.x, qy += q.y;
    }
    if (n < 1 || stage == 1) break;
    const Vec2d centre{qx / n, qy / n};
    double radius = 0;
    for (int k = 0; k < int(n); ++k) radius = std::max(radius, std::hypot(passed[size_t(k)].x - centre.x, passed[size_t(k)].y - centre.y));
    bundle = {centre, radius + 2.0 * bundle.radius_mm * std::sqrt(std::numbers::pi / kRays)};  // two point spacings
  }
  if (n < kMinLandings) return std::nullopt;
  const double variance = std::max(0.0, sxx / n - (sx / n) * (sx / n) + syy / n - (sy / n) * (sy / n));
  return 2.0 * std::sqrt(2.0 * variance);
}

}  // namespace lr
