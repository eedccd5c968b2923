#include "lens_tools/ghosts.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>

#include "core/rng.h"

namespace lr {

namespace {

// A paraxial ray (y, n u) and the product of the apertures' limits on the entrance height.
struct ParaxialRay {
  double y = 1, nu = 0;  // per unit entrance height
  double n = 1;          // signed: negative while the light runs toward the scene
  double y_max = INFINITY;
  double transmittance = 1;  // product of 1 - R over the refractions
};

}  // namespace

std::vector<GhostPrediction> predict_ghosts(const LensSystem& lens_in, double wavelength_nm) {
  const LensSystem lens = lens_in.at_wavelength(wavelength_nm);
  const auto surfaces = lens.surfaces();
  const int n = int(surfaces.size());
  const double front_z = lens.front_z_mm();
  const auto s_of = [&](int k) { return front_z - surfaces[size_t(k)].vertex_z_mm; };
  const auto curvature = [&](int k) { return surfaces[size_t(k)].radius_mm == 0 ? 0.0 : 1.0 / surfaces[size_t(k)].radius_mm; };
  const auto R = [&](int k) { return lens.surface_reflectance_at(k, true, 1.0, wavelength_nm); };
  // Crossing surface k (the ray at its vertex plane): the aperture limit, then refraction or
  // reflection into the signed index n2.
  const auto cross = [&](ParaxialRay& r, int k, double n2, bool reflect) {
    const double a = surfaces[size_t(k)].aperture_radius_mm;
    if (r.y != 0) r.y_max = std::min(r.y_max, a / std::abs(r.y));
    r.nu -= (n2 - r.n) * curvature(k) * r.y;
    if (!reflect && std::abs(n2) != std::abs(r.n)) r.transmittance *= 1.0 - R(k);
    r.n = n2;
  };
  const auto move = [&](ParaxialRay& r, double ds) { r.y += ds / r.n * r.nu; };
  // Forward from surface `from` (the ray at its vertex, in the medium in front) through the
  // last surface to the film.
  const auto forward_to_film = [&](ParaxialRay& r, int from) {
    for (int k = from; k < n; ++k) {
      cross(r, k, surfaces[size_t(k)].ior_behind, false);
      move(r, k + 1 < n ? s_of(k + 1) - s_of(k) : lens.film_distance_mm());
    }
  };
  ParaxialRay direct;
  forward_to_film(direct, 0);

  std::vector<GhostPrediction> out;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < j; ++i) {
      const double Ri = R(i), Rj = R(j);
      if (!(Ri > 0 && Rj > 0)) continue;
      ParaxialRay r;
      for (int k = 0; k < j; ++k) {
        cross(r, k, surfaces[size_t(k)].ior_behind, false);
        move(r, s_of(k + 1) - s_of(k));
      }
      cross(r, j, -surfaces[size_t(j)].ior_in_front, true);
      for (int k = j - 1; k > i; --k) {
        move(r, s_of(k) - s_of(k + 1));
        cross(r, k, -surfaces[size_t(k)].ior_in_front, false);
      }
      move(r, s_of(i) - s_of(i + 1));
      cross(r, i, surfaces[size_t(i)].ior_behind, true);
      move(r, s_of(i + 1) - s_of(i));
      // The leaving ray, at the rear vertex, before the move to the film.
      ParaxialRay at_rear = r;
      for (int k = i + 1; k < n; ++k) {
        cross(at_rear, k, surfaces[size_t(k)].ior_behind, false);
        if (k + 1 < n) move(at_rear, s_of(k + 1) - s_of(k));
      }
      ParaxialRay film = at_rear;
      move(film, lens.film_distance_mm());
      if (!(film.y_max > 0) || !std::isfinite(film.y_max)) continue;
      GhostPrediction g;
      g.first = i, g.second = j;
      g.magnification = film.y;
      g.entrance_radius_mm = film.y_max;
      g.film_radius_mm = std::abs(film.y) * film.y_max;
      if (at_rear.nu != 0) g.focus_z_mm = lens.film_distance_mm() + at_rear.y / at_rear.nu;
      g.reflectance_i = Ri, g.reflectance_j = Rj;
      const double area_ratio = std::pow(film.y_max / direct.y_max, 2);
      g.relative_energy = Ri * Rj * film.transmittance / direct.transmittance * area_ratio;
      out.push_back(g);
    }
  return out;
}

GhostTrace trace_ghosts(const LensSystem& lens_in, double field_deg, int rays_per_side, double wavelength_nm,
                        uint64_t seed, double beam_radius_mm) {
  LensSystem lens = lens_in;
  LensReflections settings = lens.reflections();
  settings.max_reflections = 2;
  lens.set_reflections(settings);
  const LensSystem::Surface& front = lens.surfaces().front();
  // A plane in front of the front cap, and a beam wide enough to fill it at the field angle.
  double sag_min = 0, sag_max = 0;
  for (int k = 0; k <= 64; ++k) {
    const double s = front.shape.sag_toward_film_mm(front.aperture_radius_mm * k / 64);
    sag_min = std::min(sag_min, s), sag_max = std::max(sag_max, s);
  }
  const double plane_z = front.vertex_z_mm - sag_min + 1e-3;
  const double theta = field_deg * std::numbers::pi / 180;
  const Vec3d d{-std::sin(theta), 0, -std::cos(theta)};
  const double depth = sag_max - sag_min + 1e-3;
  const double half =
      beam_radius_mm > 0 ? beam_radius_mm : front.aperture_radius_mm + depth * std::abs(std::tan(theta));
  const double cell = 2 * half / rays_per_side;
  std::map<std::pair<int, int>, TracedGhost> by_pair;
  std::map<std::pair<int, int>, std::array<double, 4>> moments;  // sum w x, w y, w r^2 (about the origin)
  GhostTrace result;
  for (int a = 0; a < rays_per_side; ++a)
    for (int b = 0; b < rays_per_side; ++b) {
      const double x = -half + (a + 0.5) * cell, y = -half + (b + 0.5) * cell;
      if (x * x + y * y > half * half) continue;
      ReflectionStream stream{hash_combine(seed, uint64_t(a) * uint64_t(rays_per_side) + uint64_t(b))};
      LensRay out;
      const ReflectingTraceOutcome o = lens.trace_from_scene_reflecting({{x, y, plane_z}, d}, stream, &out, nullptr,
                                                                         wavelength_nm);
      if (!o.passed() || !(out.direction.z < 0)) continue;
      const double w = o.trace.transmission;
      if (o.reflections == 0) {
        result.direct_energy += w;
        continue;
      }
      if (o.reflections != 2) continue;
      const double t = -out.origin.z / out.direction.z;
      const Vec2d p{out.origin.x + t * out.direction.x, out.origin.y + t * out.direction.y};
      const std::pair<int, int> key{o.reflected_at[1], o.reflected_at[0]};
      TracedGhost& g = by_pair[key];
      g.first = key.first, g.second = key.second;
      g.energy += w;
      ++g.rays;
      auto& m = moments[key];
      m[0] += w * p.x, m[1] += w * p.y, m[2] += w * (p.x * p.x + p.y * p.y);
      result.film_points.push_back(p);
      result.weights.push_back(w);
    }
  for (auto& [key, g] : by_pair) {
    const auto& m = moments[key];
    g.centroid_mm = {m[0] / g.energy, m[1] / g.energy};
    const double c2 = g.centroid_mm.x * g.centroid_mm.x + g.centroid_mm.y * g.centroid_mm.y;
    g.rms_radius_mm = std::sqrt(std::max(0.0, m[2] / g.energy - c2));
    result.ghosts.push_back(g);
  }
  return result;
}

}  // namespace lr
