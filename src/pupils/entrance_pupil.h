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
// (a 64 x 64 grid; a bin inside the field whose grid finds nothing keeps that whole disk),
// then over the disk found, dilated by three trial spacings, twice more (512 trials, then
// 12,288), so that the dilation shrinks with the disk.
//
// For y, the directions to the points of any disk of radius R that holds the passing points
// lie within delta = asin(R / |y - centre|) of w0, the direction to its centre. So the disk
// for y covers the bins alpha0 +- delta and the azimuths phi0 +- asin(sin delta / sin
// alpha0). It is then centred on the bins' centres turned to phi0 and widened by how far
// they spread and turn. Starting from the enclosing disk and narrowing from each disk found
// (a few rounds), the directions' spread shrinks to that of the pupil itself.
#pragma once
#include <optional>
#include <vector>

#include "core/vec.h"
#include "optics/lens_system.h"

namespace lr {

struct FrontPlaneDisk {
  Vec2d centre_mm;  // on the front plane, lens frame
  double radius_mm = 0;
};

class EntrancePupilBounds {
 public:
  static constexpr int kAngleBins = 384;  // over [0, pi/2)
  static constexpr int kStages = 3, kFirstGridSide = 64, kTrialsPerStage = 512, kFinalTrials = 12288;
  // Rounds of disk_for's narrowing (each from the disk of the round before).
  static constexpr int kRefinements = 3;

  // plane_z_mm: the front plane (in front of the front cap); clear_radius_mm: the front
  // cap's clear semi-aperture. The lens's current stop, iris and film distance hold.
  EntrancePupilBounds(const LensSystem& lens, double plane_z_mm, double clear_radius_mm);

  // A disk on the front plane that holds every point whose line from y passes the lens;
  // `enclosing` is a disk centred on the axis known to hold them all (the caller's bound).
  // Returns the smaller of the two, or nullopt when no direction from y reaches a bin
  // through which light passes. y: lens frame (mm), in front of the plane.
  std::optional<FrontPlaneDisk> disk_for(Vec3d y_mm, double enclosing_radius_mm) const;

  double passing_radius_mm(int bin) const { return m_radius[size_t(bin)]; }  // < 0: nothing passes
  double passing_centre_mm(int bin) const { return m_centre[size_t(bin)]; }

 private:
  // The disk that the bins of the directions from y to the points of `holding` give, for
  // `holding` a disk known to hold every passing point; nullopt when none of them passes.
  std::optional<FrontPlaneDisk> disk_from(Vec3d y_mm, const FrontPlaneDisk& holding) const;

  double m_plane_z_mm, m_build_radius_mm;
  std::vector<double> m_centre, m_radius;  // per angle bin; radius < 0 where nothing passed
};

}  // namespace lr
