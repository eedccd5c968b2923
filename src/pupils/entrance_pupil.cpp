#include "pupils/entrance_pupil.h"

#include <tbb/parallel_for.h>

#include <algorithm>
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
// Dilation of each bin's disk, in mean trial spacings (R sqrt(pi / N)).
constexpr double kDilationSpacings = 3.0;

}  // namespace

EntrancePupilBounds::EntrancePupilBounds(const LensSystem& lens, double plane_z_mm, double clear_radius_mm)
    : m_plane_z_mm(plane_z_mm), m_build_radius_mm(kBuildRadiusFactor * clear_radius_mm),
      m_centre(kAngleBins, 0.0), m_radius(kAngleBins, -1.0) {
  const bool dispersive = lens.is_dispersive();
  tbb::parallel_for(0, kAngleBins, [&](int bin) {
    Pcg32 rng(0x5eedull + uint64_t(bin));  // keyed on the bin: the same tables on any thread
    // Each stage draws its trial points over the previous stage's dilated disk (the first
    // over the build disk), so the dilation, three trial spacings, shrinks with the disk.
    Vec2d centre{0, 0};
    double search_radius = m_build_radius_mm;
    std::vector<Vec2d> passed;
    for (int stage = 0; stage < kStages; ++stage) {
      passed.clear();
      // The first stage is stratified over the build disk (kFirstGridSide^2 cells, one trial
      // each), so that a passing region larger than a cell is not missed by chance.
      const int trials = stage == 0 ? kFirstGridSide * kFirstGridSide : stage + 1 < kStages ? kTrialsPerStage : kFinalTrials;
      for (int i = 0; i < trials; ++i) {
        const double alpha = (bin + rng.next_double()) * (kMaxAngle / kAngleBins);
        const Vec3d w{std::sin(alpha), 0.0, std::cos(alpha)};  // azimuth 0, toward the scene
        Vec2d u{rng.next_double(), rng.next_double()};
        if (stage == 0) u = {((i % kFirstGridSide) + u.x) / kFirstGridSide, ((i / kFirstGridSide) + u.y) / kFirstGridSide};
        const Vec2d p = centre + concentric_sample_disk(u) * search_radius;
        const double wavelength_nm = dispersive ? 380.0 + 400.0 * rng.next_double() : kWavelengthD_nm;
        LensRay out;
        const TraceOutcome t = lens.trace_from_scene({{p.x, p.y, m_plane_z_mm}, -w}, &out, nullptr, wavelength_nm);
        if (t.passed() && out.direction.z < 0) passed.push_back(p);
      }
      if (passed.empty()) return;
      double x_lo = passed[0].x, x_hi = passed[0].x;
      for (const Vec2d& p : passed) x_lo = std::min(x_lo, p.x), x_hi = std::max(x_hi, p.x);
      const double c = 0.5 * (x_lo + x_hi);
      double rho = 0;
      for (const Vec2d& p : passed) rho = std::max(rho, std::hypot(p.x - c, p.y));
      const double dilated = rho + kDilationSpacings * search_radius * std::sqrt(std::numbers::pi / trials);
      if (dilated >= search_radius && stage > 0) break;  // no tighter than the last stage
      centre = {c, 0};
      search_radius = dilated;
    }
    m_centre[size_t(bin)] = centre.x;
    m_radius[size_t(bin)] = search_radius;
  });
  // Light passes a rotationally symmetric lens for the directions up to the edge of its field
  // and not beyond: a bin inside that range whose trials found nothing (a passing region
  // smaller than a first-stage cell) is not known to be empty, and keeps the build disk.
  int last_passing = -1;
  for (int bin = 0; bin < kAngleBins; ++bin)
    if (m_radius[size_t(bin)] >= 0) last_passing = bin;
  for (int bin = 0; bin < last_passing; ++bin)
    if (m_radius[size_t(bin)] < 0) m_centre[size_t(bin)] = 0, m_radius[size_t(bin)] = m_build_radius_mm;
}

std::optional<FrontPlaneDisk> EntrancePupilBounds::disk_for(Vec3d y, double enclosing_radius_mm) const {
  FrontPlaneDisk disk{{0, 0}, enclosing_radius_mm};
  if (enclosing_radius_mm > m_build_radius_mm) return disk;  // beyond what the trials saw
  // Every passing point lies in `disk`, so the directions that matter are those from y to
  // its points; the bins and azimuths they span give a new disk that holds every passing
  // point too. The first disk is the enclosing one; each round starts from the last, and
  // the smaller its angle seen from y, the tighter the next (from 3 m, the enclosing disk of
  // the double Gauss spans 0.5 degrees, a pupil of f/8 0.06).
  for (int round = 0; round < kRefinements; ++round) {
    const std::optional<FrontPlaneDisk> next = disk_from(y, disk);
    if (!next) return std::nullopt;
    if (!(next->radius_mm < disk.radius_mm)) break;
    disk = *next;
  }
  return disk;
}

std::optional<FrontPlaneDisk> EntrancePupilBounds::disk_from(Vec3d y, const FrontPlaneDisk& holding) const {
  const Vec3d to_y{y.x - holding.centre_mm.x, y.y - holding.centre_mm.y, y.z - m_plane_z_mm};
  const double distance = length(to_y);
  if (!(distance > holding.radius_mm)) return holding;
  const Vec3d w0 = to_y / distance;
  const double alpha0 = std::acos(std::clamp(w0.z, -1.0, 1.0));
  const double phi0 = std::atan2(w0.y, w0.x);
  const double delta = std::asin(holding.radius_mm / distance);
  const int bin_lo = std::max(0, int(std::floor((alpha0 - delta) / kMaxAngle * kAngleBins)));
  const int bin_hi = std::min(kAngleBins - 1, int(std::floor((alpha0 + delta) / kMaxAngle * kAngleBins)));
  double rho = -1, c_lo = 0, c_hi = 0;
  for (int b = bin_lo; b <= bin_hi; ++b) {
    if (m_radius[size_t(b)] < 0) continue;
    if (rho < 0) c_lo = c_hi = m_centre[size_t(b)];
    rho = std::max(rho, m_radius[size_t(b)]);
    c_lo = std::min(c_lo, m_centre[size_t(b)]), c_hi = std::max(c_hi, m_centre[size_t(b)]);
  }
  if (rho < 0) return std::nullopt;  // no direction from y reaches a bin that passes light
  // The directions' azimuths lie within phi0 +- dphi; a point at distance |c| from the axis
  // turned by up to dphi moves by at most 2 |c| sin(dphi / 2).
  const double dphi = alpha0 > delta ? std::asin(std::min(1.0, std::sin(delta) / std::sin(alpha0))) : std::numbers::pi;
  const double c_mid = 0.5 * (c_lo + c_hi);
  const double radius = rho + 0.5 * (c_hi - c_lo) + 2.0 * std::max(std::abs(c_lo), std::abs(c_hi)) * std::sin(0.5 * dphi);
  return FrontPlaneDisk{{c_mid * std::cos(phi0), c_mid * std::sin(phi0)}, radius};
}

}  // namespace lr
