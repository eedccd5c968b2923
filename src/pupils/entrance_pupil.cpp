#include "pupils/entrance_pupil.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <numbers>

#include "core/rng.h"
#include "core/sampling.h"

namespace lr {

namespace {

constexpr double kMaxAngle = 0.5 * std::numbers::pi;
// Trial points cover a disk this many times the front cap's clear radius: a line that passes
// from a scene point whose enclosing disk is larger falls back to that disk (disk_for).
constexpr double kBuildRadiusFactor = 2.0;
// Dilation of each bin's disks, in mean trial spacings (R sqrt(pi / N)): the hull of N
// uniform points in a smooth convex region lies within about (log N / N)^(2/3) R of its
// boundary (Renyi and Sulanke 1963), 0.012 R for the final stage's few thousand passing
// points, where 1.5 spacings is 0.029 R.
constexpr double kDilationSpacings = 1.5;
// The disk pair's centres are searched on the meridian over the bin's disk centre +- this
// many of its radii, in kPairSteps steps (far centres make nearly straight edges).
constexpr double kPairSearchRadii = 6.0;
constexpr int kPairSteps = 97;

double cross(Vec2d o, Vec2d a, Vec2d b) { return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x); }

// The convex hull of the points (Andrew's monotone chain), counterclockwise.
std::vector<Vec2d> convex_hull(std::vector<Vec2d> points) {
  std::sort(points.begin(), points.end(), [](Vec2d a, Vec2d b) { return a.x < b.x || (a.x == b.x && a.y < b.y); });
  if (points.size() < 3) return points;
  std::vector<Vec2d> hull(2 * points.size());
  size_t k = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], points[i]) <= 0) --k;
    hull[k++] = points[i];
  }
  for (size_t i = points.size() - 1, lower = k + 1; i-- > 0;) {
    while (k >= lower && cross(hull[k - 2], hull[k - 1], points[i]) <= 0) --k;
    hull[k++] = points[i];
  }
  hull.resize(k - 1);
  return hull;
}

// The pair of disks centred on the meridian (y = 0) whose intersection is the smallest that
// holds `hull` (each disk's radius its centre's farthest hull point, plus `dilation`): a
// coarse search over both centres, then a fine one around the best pair.
std::array<FrontPlaneDisk, 2> fit_disk_pair(const std::vector<Vec2d>& hull, double centre, double radius,
                                            double dilation) {
  const auto disk_at = [&](double c) {
    double r = 0;
    for (const Vec2d& h : hull) r = std::max(r, std::hypot(h.x - c, h.y));
    return FrontPlaneDisk{{c, 0}, r + dilation};
  };
  const double span = radius * kPairSearchRadii, step = 2 * span / (kPairSteps - 1);
  std::array<FrontPlaneDisk, kPairSteps> coarse;
  for (int k = 0; k < kPairSteps; ++k) coarse[size_t(k)] = disk_at(centre - span + k * step);
  std::array<FrontPlaneDisk, 2> best{coarse[kPairSteps / 2], coarse[kPairSteps / 2]};
  double best_area = disk_intersection_area_mm2(best[0], best[1]);
  for (int a = 0; a < kPairSteps; ++a)
    for (int b = a; b < kPairSteps; ++b) {
      const double area = disk_intersection_area_mm2(coarse[size_t(a)], coarse[size_t(b)]);
      if (area < best_area) best_area = area, best = {coarse[size_t(a)], coarse[size_t(b)]};
    }
  // Within a coarse step of each centre.
  constexpr int kFineSteps = 17;
  std::array<std::array<FrontPlaneDisk, kFineSteps>, 2> fine;
  for (int k = 0; k < 2; ++k)
    for (int i = 0; i < kFineSteps; ++i)
      fine[size_t(k)][size_t(i)] = disk_at(best[size_t(k)].centre_mm.x + step * (2.0 * i / (kFineSteps - 1) - 1.0));
  for (const FrontPlaneDisk& a : fine[0])
    for (const FrontPlaneDisk& b : fine[1]) {
      const double area = disk_intersection_area_mm2(a, b);
      if (area < best_area) best_area = area, best = {a, b};
    }
  return best;
}

}  // namespace

double disk_intersection_area_mm2(const FrontPlaneDisk& a, const FrontPlaneDisk& b) {
  // (Front-plane millimetres: no scaling against overflow, so no hypot.)
  const double cx = a.centre_mm.x - b.centre_mm.x, cy = a.centre_mm.y - b.centre_mm.y;
  const double d = std::sqrt(cx * cx + cy * cy);
  const double r1 = a.radius_mm, r2 = b.radius_mm;
  if (d >= r1 + r2) return 0.0;
  if (d <= std::abs(r1 - r2)) return std::numbers::pi * std::min(r1, r2) * std::min(r1, r2);
  // Two circular segments, each r^2 acos(x / r) - x h, x the distance from its centre to the
  // common chord and h = sqrt(r^2 - x^2) the chord's half-length, the same for both.
  const double x1 = (d * d + r1 * r1 - r2 * r2) / (2 * d), x2 = d - x1;
  const double h = std::sqrt(std::max(0.0, r1 * r1 - x1 * x1));
  return r1 * r1 * std::acos(std::clamp(x1 / r1, -1.0, 1.0)) + r2 * r2 * std::acos(std::clamp(x2 / r2, -1.0, 1.0)) -
         d * h;
}

FrontPlaneRegion FrontPlaneRegion::of(const FrontPlaneDisk& disk) {
  return {disk, disk, std::numbers::pi * disk.radius_mm * disk.radius_mm};
}

FrontPlaneRegion FrontPlaneRegion::of(const FrontPlaneDisk& a, const FrontPlaneDisk& b) {
  const FrontPlaneDisk& small = a.radius_mm <= b.radius_mm ? a : b;
  const FrontPlaneDisk& large = a.radius_mm <= b.radius_mm ? b : a;
  const double small_area = std::numbers::pi * small.radius_mm * small.radius_mm;
  const double area = disk_intersection_area_mm2(small, large);
  if (!(area >= kMinCoverage * small_area) || area >= small_area) return of(small);
  return {small, large, area};
}

std::optional<Vec2d> FrontPlaneRegion::sample(Vec2d u) const {
  uint64_t key = 0x3e91'0b5dULL;
  Vec2d v = u;
  for (int i = 0; i < kMaxTries; ++i) {
    const Vec2d q = first.centre_mm + concentric_sample_disk(v) * first.radius_mm;
    if (second.contains(q)) return q;
    if (i == 0) key = hash_combine(hash_combine(key, std::bit_cast<uint64_t>(u.x)), std::bit_cast<uint64_t>(u.y));
    v = {bits_to_unit_double(mix_bits(key + uint64_t(2 * i + 1))), bits_to_unit_double(mix_bits(key + uint64_t(2 * i + 2)))};
  }
  return std::nullopt;
}

EntrancePupilBounds::EntrancePupilBounds(const LensSystem& lens, double plane_z_mm, double clear_radius_mm,
                                         double film_radius_mm)
    : m_plane_z_mm(plane_z_mm), m_build_radius_mm(kBuildRadiusFactor * clear_radius_mm), m_film_radius_mm(film_radius_mm),
      m_centre(kAngleBins, 0.0), m_radius(kAngleBins, -1.0),
      m_pair_centre{std::vector<double>(kAngleBins, 0.0), std::vector<double>(kAngleBins, 0.0)},
      m_pair_radius{std::vector<double>(kAngleBins, -1.0), std::vector<double>(kAngleBins, -1.0)} {
  for (int k = 0; k <= kAngleBins; ++k) m_bin_edge_cos[size_t(k)] = std::cos(k * (kMaxAngle / kAngleBins));
  const bool dispersive = lens.is_dispersive();
  tbb::parallel_for(0, kAngleBins, [&](int bin) {
    Pcg32 rng(0x5eedull + uint64_t(bin));  // keyed on the bin: the same tables on any thread
    // Each stage draws its trial points over the previous stage's dilated disk (the first
    // over the build disk), so the dilation, three trial spacings, shrinks with the disk.
    Vec2d centre{0, 0};
    double search_radius = m_build_radius_mm;
    std::vector<Vec2d> passed;
    double dilation = 0;  // of the last stage's points, for the disk pair
    for (int stage = 0; stage < kStages; ++stage) {
      passed.clear();
      // The first stage is stratified over the build disk (kFirstGridSide^2 cells, one trial
      // each), so that a passing region larger than a cell is not missed by chance.
      const int trials = stage == 0 ? kFirstGridSide * kFirstGridSide : stage + 1 < kStages ? kTrialsPerStage : kFinalTrials;
      // The trials go through the lens LensRayBatch::kCapacity at a time (the vector trace).
      LensRayBatch batch;
      batch.spectral = dispersive;
      std::array<Vec2d, LensRayBatch::kCapacity> points;
      for (int first = 0; first < trials; first += LensRayBatch::kCapacity) {
        batch.count = std::min(LensRayBatch::kCapacity, trials - first);
        for (int j = 0; j < batch.count; ++j) {
          const int i = first + j;
          const double alpha = (bin + rng.next_double()) * (kMaxAngle / kAngleBins);
          const Vec3d w{std::sin(alpha), 0.0, std::cos(alpha)};  // azimuth 0, toward the scene
          Vec2d u{rng.next_double(), rng.next_double()};
          if (stage == 0) u = {((i % kFirstGridSide) + u.x) / kFirstGridSide, ((i / kFirstGridSide) + u.y) / kFirstGridSide};
          const Vec2d p = centre + concentric_sample_disk(u) * search_radius;
          batch.wavelength_nm[j] = dispersive ? 380.0 + 400.0 * rng.next_double() : kWavelengthD_nm;
          batch.set(j, {{p.x, p.y, m_plane_z_mm}, -w});
          points[size_t(j)] = p;
        }
        lens.trace_from_scene_batch(batch);
        for (int j = 0; j < batch.count; ++j) {
          if (batch.fate[j] != RayFate::Passed || !(batch.dz[j] < 0)) continue;
          // Where it meets the film plane (z = 0).
          const double t_film = -batch.oz[j] / batch.dz[j];
          if (std::hypot(batch.ox[j] + t_film * batch.dx[j], batch.oy[j] + t_film * batch.dy[j]) <= m_film_radius_mm)
            passed.push_back(points[size_t(j)]);
        }
      }
      if (passed.empty()) return;
      double x_lo = passed[0].x, x_hi = passed[0].x;
      for (const Vec2d& p : passed) x_lo = std::min(x_lo, p.x), x_hi = std::max(x_hi, p.x);
      const double c = 0.5 * (x_lo + x_hi);
      double rho = 0;
      for (const Vec2d& p : passed) rho = std::max(rho, std::hypot(p.x - c, p.y));
      dilation = kDilationSpacings * search_radius * std::sqrt(std::numbers::pi / trials);
      const double dilated = rho + dilation;
      if (dilated >= search_radius && stage > 0) break;  // no tighter than the last stage
      centre = {c, 0};
      search_radius = dilated;
    }
    m_centre[size_t(bin)] = centre.x;
    m_radius[size_t(bin)] = search_radius;
    // The pair from the last stage's passing points (each inside the disk kept).
    const std::array<FrontPlaneDisk, 2> pair = fit_disk_pair(convex_hull(passed), centre.x, search_radius, dilation);
    for (int k = 0; k < 2; ++k) {
      m_pair_centre[k][size_t(bin)] = pair[size_t(k)].centre_mm.x;
      m_pair_radius[k][size_t(bin)] = pair[size_t(k)].radius_mm;
    }
  });
  // Light passes a rotationally symmetric lens for the directions up to the edge of its field
  // and not beyond: a bin inside that range whose trials found nothing (a passing region
  // smaller than a first-stage cell) is not known to be empty, and keeps the build disk.
  int last_passing = -1;
  for (int bin = 0; bin < kAngleBins; ++bin)
    if (m_radius[size_t(bin)] >= 0) last_passing = bin;
  for (int bin = 0; bin < last_passing; ++bin)
    if (m_radius[size_t(bin)] < 0) {
      m_centre[size_t(bin)] = 0, m_radius[size_t(bin)] = m_build_radius_mm;
      for (int k = 0; k < 2; ++k) m_pair_centre[k][size_t(bin)] = 0, m_pair_radius[k][size_t(bin)] = m_build_radius_mm;
    }
}

std::optional<FrontPlaneRegion> EntrancePupilBounds::region_for(Vec3d y, double enclosing_radius_mm) const {
  Narrowed narrowed = narrow(y, enclosing_radius_mm);
  if (!narrowed.disk) return std::nullopt;
  FrontPlaneRegion region = FrontPlaneRegion::of(*narrowed.disk);
  if (enclosing_radius_mm > m_build_radius_mm) return region;
  // The directions that matter are those to the points of disk_for's disk (it holds every
  // passing point); each disk of the pairs spread over them holds every passing point too.
  // Where the narrowing stopped because a round could not shrink the disk, that round
  // already found them.
  if (!narrowed.spread_known) narrowed.spread = spread_from(y, *narrowed.disk);
  const std::optional<DirectionSpread>& spread = narrowed.spread;
  if (!spread) return region;
  const std::optional<FrontPlaneDisk> a = spread_disk(*spread, m_pair_centre[0], m_pair_radius[0]);
  const std::optional<FrontPlaneDisk> b = spread_disk(*spread, m_pair_centre[1], m_pair_radius[1]);
  if (!a || !b) return region;
  const FrontPlaneRegion pair = FrontPlaneRegion::of(*a, *b);
  return pair.area_mm2 < region.area_mm2 ? pair : region;
}

std::optional<FrontPlaneDisk> EntrancePupilBounds::disk_for(Vec3d y, double enclosing_radius_mm) const {
  return narrow(y, enclosing_radius_mm).disk;
}

EntrancePupilBounds::Narrowed EntrancePupilBounds::narrow(Vec3d y, double enclosing_radius_mm) const {
  Narrowed narrowed;
  narrowed.disk = FrontPlaneDisk{{0, 0}, enclosing_radius_mm};
  if (enclosing_radius_mm > m_build_radius_mm) return narrowed;  // beyond what the trials saw
  FrontPlaneDisk& disk = *narrowed.disk;
  // Every passing point lies in `disk`, so the directions that matter are those from y to
  // its points; the bins and azimuths they span give a new disk that holds every passing
  // point too. The first disk is the enclosing one; each round starts from the last, and
  // the smaller its angle seen from y, the tighter the next (from 3 m, the enclosing disk of
  // the double Gauss spans 0.5 degrees, a pupil of f/8 0.06).
  for (int round = 0; round < kRefinements; ++round) {
    const std::optional<DirectionSpread> spread = spread_from(y, disk);
    // No spread (y inside the disk's reach): the disk stands.
    const std::optional<FrontPlaneDisk> next = spread ? spread_disk(*spread, m_centre, m_radius) : disk;
    if (!next) return {};  // no direction from y reaches a bin that passes light
    if (!(next->radius_mm < disk.radius_mm)) {
      narrowed.spread = spread, narrowed.spread_known = true;
      break;
    }
    disk = *next;
  }
  return narrowed;
}

int EntrancePupilBounds::angle_bin(double cos_alpha) const {
  if (!(cos_alpha > 0)) return kAngleBins;  // alpha >= pi/2 (or NaN)
  if (cos_alpha >= 1) return 0;
  // A first guess from acos x ~ sqrt(1 - x) (a0 + a1 x + a2 x^2 + a3 x^3) on [0, 1], within
  // 5e-5 rad (Abramowitz and Stegun 4.4.45), a 160th of a bin; then the bin whose edges'
  // cosines hold cos_alpha (edge_cos[k + 1] < cos_alpha <= edge_cos[k]), at most a step away.
  const double x = cos_alpha;
  const double acos_x = std::sqrt(1 - x) * (1.5707288 + x * (-0.2121144 + x * (0.0742610 + x * -0.0187293)));
  int k = std::min(kAngleBins, int(acos_x * (kAngleBins / kMaxAngle)));
  while (k > 0 && cos_alpha > m_bin_edge_cos[size_t(k)]) --k;
  while (k < kAngleBins && !(cos_alpha > m_bin_edge_cos[size_t(k) + 1])) ++k;
  return k;
}

std::optional<EntrancePupilBounds::DirectionSpread> EntrancePupilBounds::spread_from(Vec3d y,
                                                                                  const FrontPlaneDisk& holding) const {
  // v = y - c, |v| = d, at alpha0 from the axis; R = holding's radius, delta = asin(R / d).
  // No angle is needed: with e = sqrt(d^2 - R^2) (d cos delta) and rho = |v_r| (d sin alpha0),
  //   cos(alpha0 -+ delta) = (v_z e +- rho R) / d^2,   sin(alpha0 - delta) = (rho e - v_z R) / d^2,
  // and the bins are those of these cosines (angle_bin).
  const double vx = y.x - holding.centre_mm.x, vy = y.y - holding.centre_mm.y, vz = y.z - m_plane_z_mm;
  const double R = holding.radius_mm, rho2 = vx * vx + vy * vy, d2 = rho2 + vz * vz;
  if (!(d2 > R * R)) return std::nullopt;
  const double e = std::sqrt(d2 - R * R), rho = std::sqrt(rho2), inv_d2 = 1 / d2;
  const bool off_axis = rho * e > vz * R;  // alpha0 > delta: the directions do not hold the axis
  // The directions' azimuths lie within phi0 +- dphi, sin dphi = sin delta / sin alpha0 = R /
  // rho (dphi = pi where the directions hold the axis). Without the angles themselves:
  // sin^2(dphi / 2) = (1 - cos dphi) / 2 = s^2 / (2 (1 + sqrt(1 - s^2))) for s = sin dphi,
  // = R^2 / (2 rho (rho + sqrt(rho^2 - R^2))), at most 1/2 (dphi <= pi/2).
  double sin_half_turn = 1;
  if (off_axis)
    sin_half_turn = std::sqrt(std::min(0.5, 0.5 * R * R / (rho * (rho + std::sqrt(std::max(0.0, rho2 - R * R))))));
  const Vec2d azimuth = rho > 0 ? Vec2d{vx / rho, vy / rho} : Vec2d{1, 0};
  return DirectionSpread{off_axis ? angle_bin((vz * e + rho * R) * inv_d2) : 0,
                         std::min(kAngleBins - 1, angle_bin((vz * e - rho * R) * inv_d2)), azimuth, sin_half_turn};
}

std::optional<FrontPlaneDisk> EntrancePupilBounds::spread_disk(const DirectionSpread& spread,
                                                               const std::vector<double>& centre,
                                                               const std::vector<double>& radius) const {
  double rho = -1, c_lo = 0, c_hi = 0;
  for (int b = spread.bin_lo; b <= spread.bin_hi; ++b) {
    if (radius[size_t(b)] < 0) continue;
    if (rho < 0) c_lo = c_hi = centre[size_t(b)];
    rho = std::max(rho, radius[size_t(b)]);
    c_lo = std::min(c_lo, centre[size_t(b)]), c_hi = std::max(c_hi, centre[size_t(b)]);
  }
  if (rho < 0) return std::nullopt;
  // A point at distance |c| from the axis turned by up to dphi moves by at most 2 |c| sin(dphi / 2).
  const double c_mid = 0.5 * (c_lo + c_hi);
  const double r = rho + 0.5 * (c_hi - c_lo) + 2.0 * std::max(std::abs(c_lo), std::abs(c_hi)) * spread.sin_half_turn;
  return FrontPlaneDisk{spread.azimuth * c_mid, r};
}

}  // namespace lr
