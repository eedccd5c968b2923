#include "lens_tools/ghosts.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>

#include <tbb/parallel_for.h>

#include "core/error.h"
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

// A collimated beam toward the lens at field_deg (in the x-z plane, or the y-z plane for
// `meridional`): its rays start on a plane just in front of the front cap, over a disk of
// radius `half` about the axis wide enough to fill the cap at that angle (or the given
// radius).
struct CollimatedBeam {
  double plane_z = 0;
  double half = 0;
  Vec3d direction;
};
CollimatedBeam collimated_beam(const LensSystem& lens, double field_deg, bool meridional, double beam_radius_mm) {
  const LensSystem::Surface& front = lens.surfaces().front();
  double sag_min = 0, sag_max = 0;
  for (int k = 0; k <= 64; ++k) {
    const double s = front.shape.sag_toward_film_mm(front.aperture_radius_mm * k / 64);
    sag_min = std::min(sag_min, s), sag_max = std::max(sag_max, s);
  }
  const double theta = field_deg * std::numbers::pi / 180;
  const double depth = sag_max - sag_min + 1e-3;
  CollimatedBeam beam;
  beam.plane_z = front.vertex_z_mm - sag_min + 1e-3;
  beam.direction = meridional ? Vec3d{0, -std::sin(theta), -std::cos(theta)} : Vec3d{-std::sin(theta), 0, -std::cos(theta)};
  beam.half = beam_radius_mm > 0 ? beam_radius_mm : front.aperture_radius_mm + depth * std::abs(std::tan(theta));
  return beam;
}

// Where a ray leaving the rear toward the film meets it.
Vec2d film_point(const LensRay& out) {
  const double t = -out.origin.z / out.direction.z;
  return {out.origin.x + t * out.direction.x, out.origin.y + t * out.direction.y};
}

// The surfaces a ghost can reflect at: those with reflectance (an index change), and the
// film plane (index = surface count) with a sensor reflectance.
std::vector<int> reflecting_surfaces(const LensSystem& lens) {
  std::vector<int> out;
  const int n = int(lens.surfaces().size());
  for (int k = 0; k < n; ++k)
    if (lens.surface_reflectance_at(k, true, 1.0, 550) > 0) out.push_back(k);
  if (lens.reflections().sensor_reflectance > 0) out.push_back(n);
  return out;
}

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
  const CollimatedBeam beam = collimated_beam(lens, field_deg, false, beam_radius_mm);
  const double plane_z = beam.plane_z, half = beam.half;
  const Vec3d d = beam.direction;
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
      const Vec2d p = film_point(out);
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

Vec2d ghost_image_pixel_centre_mm(const GhostImage& image, int col, int row) {
  return {-(col + 0.5 - 0.5 * image.width_px) * image.pixel_mm, (row + 0.5 - 0.5 * image.height_px) * image.pixel_mm};
}

GhostImage render_ghost_image(const LensSystem& lens, const GhostImageOptions& o) {
  LR_CHECK(o.width_px >= 2 && o.rays_per_side >= 1 && o.film_diagonal_mm > 0 && !o.wavelengths_nm.empty());
  GhostImage image;
  image.width_px = o.width_px;
  image.height_px = std::max(1, int(std::lround(o.width_px * 2.0 / 3.0)));
  image.pixel_mm = o.film_diagonal_mm * 3 / std::sqrt(13.0) / o.width_px;  // 3:2: width = diagonal 3 / sqrt(13)
  const double pixel_area = image.pixel_mm * image.pixel_mm;
  std::vector<std::array<int, 2>> pairs;  // {i, j}: reflects at j, then i
  if (o.only_pair) {
    pairs.push_back(*o.only_pair);
  } else {
    const std::vector<int> reflecting = reflecting_surfaces(lens);
    for (size_t b = 0; b < reflecting.size(); ++b)
      for (size_t a = 0; a < b; ++a) pairs.push_back({reflecting[a], reflecting[b]});
  }
  size_t stats_channel = 0;
  for (size_t c = 0; c < o.wavelengths_nm.size(); ++c)
    if (std::abs(o.wavelengths_nm[c] - 550) < std::abs(o.wavelengths_nm[stats_channel] - 550)) stats_channel = c;
  image.stats_wavelength_nm = o.wavelengths_nm[stats_channel];

  const CollimatedBeam beam = collimated_beam(lens, o.field_deg, false, 0);
  const int n_side = o.rays_per_side;
  const double cell = 2 * beam.half / n_side;
  // The beam's rays: a jittered grid over the disk (the jitter breaks the grid's moire on
  // the film), the same for every ghost.
  std::vector<LensRay> rays;
  for (int a = 0; a < n_side; ++a)
    for (int b = 0; b < n_side; ++b) {
      const uint64_t key = hash_combine(o.seed, uint64_t(a) * uint64_t(n_side) + uint64_t(b));
      const double x = -beam.half + (a + bits_to_unit_double(mix_bits(key))) * cell;
      const double y = -beam.half + (b + bits_to_unit_double(mix_bits(key + 1))) * cell;
      if (x * x + y * y <= beam.half * beam.half) rays.push_back({{x, y, beam.plane_z}, beam.direction});
    }

  for (size_t c = 0; c < o.wavelengths_nm.size(); ++c) {
    const double nm = o.wavelengths_nm[c];
    double direct = 0;
    for (const LensRay& ray : rays) {
      LensRay out;
      const ReflectingTraceOutcome t = lens.trace_from_scene_along(ray, {-1, -1}, &out, nullptr, nm);
      if (t.passed() && out.direction.z < 0) direct += t.trace.transmission;
    }
    // Each ghost into its own buffer, a batch of ghosts at a time in parallel, the buffers
    // summed in pair order: the image does not depend on the threads, and the memory is a
    // batch's buffers, not one per ghost.
    constexpr size_t kBatch = 8;
    const size_t pixels = size_t(image.width_px) * size_t(image.height_px);
    std::vector<double> sums(pixels, 0.0);
    std::vector<std::vector<double>> per_pair(kBatch);
    std::vector<TracedGhost> stats(pairs.size());
    for (size_t first = 0; first < pairs.size(); first += kBatch) {
      const size_t count = std::min(kBatch, pairs.size() - first);
      tbb::parallel_for(size_t(0), count, [&](size_t b) {
        const size_t k = first + b;
        const std::array<int, 2>& pair = pairs[k];
        std::vector<double>& buffer = per_pair[b];
        buffer.assign(pixels, 0.0);
        TracedGhost& g = stats[k];
        g.first = pair[0], g.second = pair[1];
        double mx = 0, my = 0, mr2 = 0;
        for (const LensRay& ray : rays) {
          LensRay out;
          const ReflectingTraceOutcome t = lens.trace_from_scene_along(ray, {pair[1], pair[0]}, &out, nullptr, nm);
          if (!t.passed() || t.reflections != 2 || !(out.direction.z < 0) || !(t.trace.transmission > 0)) continue;
          const double w = t.trace.transmission;
          const Vec2d p = film_point(out);
          g.energy += w, ++g.rays;
          mx += w * p.x, my += w * p.y, mr2 += w * (p.x * p.x + p.y * p.y);
          // Bilinear splat about the point's continuous pixel position (centres at +0.5).
          const double u = -p.x / image.pixel_mm + 0.5 * image.width_px - 0.5;
          const double v = p.y / image.pixel_mm + 0.5 * image.height_px - 0.5;
          if (!(u > -1 && v > -1 && u < image.width_px && v < image.height_px)) continue;
          const int u0 = int(std::floor(u)), v0 = int(std::floor(v));
          const double fu = u - u0, fv = v - v0;
          for (int dv = 0; dv < 2; ++dv)
            for (int du = 0; du < 2; ++du) {
              const int col = u0 + du, row = v0 + dv;
              if (col < 0 || row < 0 || col >= image.width_px || row >= image.height_px) continue;
              buffer[size_t(row) * size_t(image.width_px) + size_t(col)] += w * (du ? fu : 1 - fu) * (dv ? fv : 1 - fv);
            }
        }
        if (g.rays == 0) return;
        g.centroid_mm = {mx / g.energy, my / g.energy};
        g.rms_radius_mm = std::sqrt(std::max(0.0, mr2 / g.energy - (g.centroid_mm.x * g.centroid_mm.x +
                                                                     g.centroid_mm.y * g.centroid_mm.y)));
        g.energy = direct > 0 ? g.energy / direct : 0;
      });
      for (size_t b = 0; b < count; ++b) {
        for (size_t i = 0; i < pixels; ++i) sums[i] += per_pair[b][i];
        if (c == stats_channel && stats[first + b].rays > 0) image.ghosts.push_back(stats[first + b]);
      }
    }
    const double scale = direct > 0 ? 1.0 / (direct * pixel_area) : 0.0;
    for (double& v : sums) v *= scale;
    image.channels.push_back(std::move(sums));
  }
  std::stable_sort(image.ghosts.begin(), image.ghosts.end(),
                   [](const TracedGhost& a, const TracedGhost& b) { return a.energy > b.energy; });
  return image;
}

std::vector<std::vector<Vec3d>> trace_ghost_fan(const LensSystem& lens, int first, int second, double field_deg,
                                                int rays, double film_radius_mm, double wavelength_nm,
                                                double lead_mm) {
  LR_CHECK(rays >= 1 && first < second);
  const CollimatedBeam beam = collimated_beam(lens, field_deg, true, 0);
  // Many heights, then an even pick of those that reach the film.
  constexpr int kHeights = 801;
  std::vector<std::vector<Vec3d>> reaching;
  for (int k = 0; k < kHeights; ++k) {
    const double y = beam.half * (2.0 * k / (kHeights - 1) - 1.0);
    const LensRay ray{{0, y, beam.plane_z}, beam.direction};
    std::vector<LensHit> path;
    LensRay out;
    const ReflectingTraceOutcome t = lens.trace_from_scene_along(ray, {second, first}, &out, &path, wavelength_nm);
    if (!t.passed() || t.reflections != 2 || !(out.direction.z < 0)) continue;
    const Vec2d p = film_point(out);
    if (!(std::hypot(p.x, p.y) <= film_radius_mm)) continue;
    std::vector<Vec3d> points{ray.origin - ray.direction * lead_mm};
    for (const LensHit& h : path) points.push_back(h.point);
    points.push_back({p.x, p.y, 0});
    reaching.push_back(std::move(points));
  }
  if (int(reaching.size()) <= rays) return reaching;
  std::vector<std::vector<Vec3d>> picked;
  for (int k = 0; k < rays; ++k) {
    const size_t index = rays == 1 ? reaching.size() / 2 : size_t(std::lround(double(k) * double(reaching.size() - 1) / (rays - 1)));
    picked.push_back(reaching[index]);
  }
  return picked;
}

}  // namespace lr
