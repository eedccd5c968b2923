// Where the light tracer's joins draw lens points (issue 21): the entrance pupil seen from
// a scene point, the mirror image of the exit-pupil tables (exit_pupil.h).
//
// A join from scene point y draws a point p on the front plane (z = plane_z, just in front of
// the front cap) and traces the line y -> p through the lens. Whether that line passes
// depends only on p and on its direction w = (y - p) / |y - p|. The lens is rotationally
// symmetric, so for a direction at angle alpha from the axis and azimuth phi, the passing
// points are those for azimuth 0 turned by phi. The tables hold, for bins of alpha, a disk
// (centre c on the meridional axis, radius rho) that contains every passing point of any
// direction in the bin. They are found by trial rays, at wavelengths spread over 380-780 nm
// for a dispersive lens: first stratified over a disk of twice the front cap's clear radius
// (a 32 x 32 grid; a bin inside the field whose grid finds nothing keeps that whole disk),
// then over the disk found, dilated by 1.5 trial spacings, twice more (2,048 trials, then
// 8,192), so that the dilation shrinks with the disk.
//
// For y, the directions to the points of any disk of radius R that holds the passing points
// lie within delta = asin(R / |y - centre|) of w0, the direction to its centre. So the disk
// for y covers the bins alpha0 +- delta and the azimuths phi0 +- asin(sin delta / sin
// alpha0). It is then centred on the bins' centres turned to phi0 and widened by how far
// they spread and turn. Starting from the enclosing disk and narrowing from each disk found
// (a few rounds), the directions' spread shrinks to that of the pupil itself.
//
// Toward the edge of the field the passing points form a cat's eye: the intersection of the
// front rim's disk and the stop's (or a rear rim's) image, which one disk bounds loosely
// (44% of it passes at 80% of the double Gauss's field, fully open). Each bin therefore also
// holds the pair of disks on the meridian whose intersection is the smallest that holds the
// final stage's passing points (dilated as the disk is), found by a search over the two
// centres (each disk's radius the farthest passing point's distance from its centre: over
// their convex hull). region_for spreads the two disks over the bins and azimuths from y as
// disk_for spreads the one, and joins draw uniformly in their intersection
// (FrontPlaneRegion: rejection from the smaller disk, the intersection's area analytic).
#pragma once
#include <array>
#include <limits>
#include <optional>
#include <vector>

#include "core/vec.h"
#include "optics/lens_system.h"

namespace lr {

struct FrontPlaneDisk {
  Vec2d centre_mm;  // on the front plane, lens frame
  double radius_mm = 0;
  bool contains(Vec2d q) const {
    const Vec2d v = q - centre_mm;
    return v.x * v.x + v.y * v.y <= radius_mm * radius_mm;
  }
};

// The area of the intersection of two disks (the circular-segment formula).
double disk_intersection_area_mm2(const FrontPlaneDisk& a, const FrontPlaneDisk& b);

// The intersection of two disks of the front plane that holds every passing point from a
// scene point: where joins draw, uniformly (one disk twice for a plain disk).
struct FrontPlaneRegion {
  FrontPlaneDisk first, second;  // first: the smaller, which sample draws from
  double area_mm2 = 0;
  bool contains(Vec2d q) const { return first.contains(q) && second.contains(q); }
  double pdf_per_mm2(Vec2d q) const { return contains(q) ? 1.0 / area_mm2 : 0.0; }
  // A point uniform over the region for the 2D sample u: rejection from `first`, the first
  // try at u itself (keeping its stratification), the others from a hash of u (so the draw
  // depends on u alone). nullopt only after kMaxTries misses: region_for keeps the
  // intersection only where it covers at least kMinCoverage of `first`, so that this
  // happens with probability below (1 - kMinCoverage)^kMaxTries = 1e-16.
  std::optional<Vec2d> sample(Vec2d u) const;
  static constexpr int kMaxTries = 128;
  static constexpr double kMinCoverage = 0.25;
  // The region of one disk, or of the pair where their intersection is smaller (and covers
  // at least kMinCoverage of the smaller disk).
  static FrontPlaneRegion of(const FrontPlaneDisk& disk);
  static FrontPlaneRegion of(const FrontPlaneDisk& a, const FrontPlaneDisk& b);
};

class EntrancePupilBounds {
 public:
  static constexpr int kAngleBins = 192;  // over [0, pi/2)
  static constexpr int kStages = 3, kFirstGridSide = 32, kTrialsPerStage = 2048, kFinalTrials = 8192;
  // Rounds of disk_for's narrowing (each from the disk of the round before).
  static constexpr int kRefinements = 3;

  // plane_z_mm: the front plane (in front of the front cap); clear_radius_mm: the front
  // cap's clear semi-aperture. The lens's current stop, iris and film distance hold. A trial
  // line counts as passing only where it lands on the film plane within film_radius_mm of
  // the axis (the film's circumscribed circle: a join's line elsewhere lands off the film;
  // infinite: wherever it lands, as the defocus spot of a point wants it).
  EntrancePupilBounds(const LensSystem& lens, double plane_z_mm, double clear_radius_mm,
                      double film_radius_mm = std::numeric_limits<double>::infinity());

  // A disk on the front plane that holds every point whose line from y passes the lens;
  // `enclosing` is a disk centred on the axis known to hold them all (the caller's bound).
  // Returns the smaller of the two, or nullopt when no direction from y reaches a bin
  // through which light passes. y: lens frame (mm), in front of the plane.
  std::optional<FrontPlaneDisk> disk_for(Vec3d y_mm, double enclosing_radius_mm) const;
  // The tighter region for joins: disk_for's disk, or where smaller the intersection of the
  // bins' disk pairs spread over the same directions. Holds every passing point too.
  std::optional<FrontPlaneRegion> region_for(Vec3d y_mm, double enclosing_radius_mm) const;

  double passing_radius_mm(int bin) const { return m_radius[size_t(bin)]; }  // < 0: nothing passes
  double film_radius_mm() const { return m_film_radius_mm; }
  double passing_centre_mm(int bin) const { return m_centre[size_t(bin)]; }
  // The angle bin of a direction at alpha from the axis, from cos alpha alone: floor(alpha /
  // (pi/2) * kAngleBins), kAngleBins for alpha >= pi/2.
  int angle_bin(double cos_alpha) const;

 private:
  // The directions from y to the points of `holding`: the bins they span and their azimuths.
  struct DirectionSpread {
    int bin_lo, bin_hi;
    Vec2d azimuth;         // (cos phi0, sin phi0), phi0 the direction to the centre's azimuth
    double sin_half_turn;  // sin(dphi / 2): the azimuths lie within phi0 +- dphi
  };
  // disk_for's disk (nullopt: no direction from y reaches a bin that passes light) and, where
  // the narrowing stopped at a round that could not shrink it (spread_known), that round's
  // spread_from of it, which region_for needs again.
  struct Narrowed {
    std::optional<FrontPlaneDisk> disk;
    std::optional<DirectionSpread> spread;
    bool spread_known = false;
  };
  Narrowed narrow(Vec3d y_mm, double enclosing_radius_mm) const;
  std::optional<DirectionSpread> spread_from(Vec3d y_mm, const FrontPlaneDisk& holding) const;
  // A disk that holds the bins' disks (centres on their meridian, `centre`, `radius` per bin)
  // turned to any azimuth of the spread; nullopt when no bin of the spread passes light.
  std::optional<FrontPlaneDisk> spread_disk(const DirectionSpread& spread, const std::vector<double>& centre,
                                            const std::vector<double>& radius) const;

  double m_plane_z_mm, m_build_radius_mm, m_film_radius_mm;
  std::array<double, kAngleBins + 1> m_bin_edge_cos;  // cos(k (pi/2) / kAngleBins): the bins' edges
  std::vector<double> m_centre, m_radius;  // per angle bin; radius < 0 where nothing passed
  // Per angle bin, the pair of disks (centres on the meridian) whose intersection holds the
  // passing points; radius < 0 where nothing passed (then m_radius is too).
  std::vector<double> m_pair_centre[2], m_pair_radius[2];
};

}  // namespace lr
