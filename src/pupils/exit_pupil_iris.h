// Private to the exit-pupil sampler: its tables for an iris with blades (exit_pupil_iris.cpp).
#pragma once
#include <atomic>
#include <vector>

#include "optics/iris.h"
#include "pupils/exit_pupil.h"

namespace lr {

// Carves the tables of the lens with the circular stop of the iris's bounding circle (the
// "circle tables": every ray through the iris passes that stop, so they cover the iris's
// pupils) down to each bin of corner angles. A cell stays active for bin k when some ray
// from a film radius of the table's interval through the cell may cross the stop inside the
// iris turned so that a corner lies anywhere in the bin (table frame: the film point on +x).
//
// Where rays through the cell cross the stop is traced: from both ends and the middle of
// the film-radius interval through the corners of blocks of B x B cells, by the batch tracer
// on the lens behind the stop (the stop unbounded). Within a block a cell's crossings lie
// in the box of the bilinearly interpolated crossings at its corners, widened by the
// interpolation's error bound, (D_xx + D_yy) / 8 from the second differences D of the
// crossings at neighbouring block corners (times 3), and by the crossings' deviation from
// linear in the film radius (twice the midpoint's). A dispersive lens behind the stop is
// traced at the band's two ends and its middle in 1/lambda^2, the box taken over all three
// and widened by the deviation from linear in wavelength as well (twice the middle's). Blocks with a corner whose ray does not
// reach the stop, or whose second differences are unknown, keep their cells (conservative).
// The iris test of a box is analytic: the box meets the union of the turned irises only if
// its nearest point to the axis lies within the largest boundary radius of the iris over
// the box's angles widened by the bin (a range maximum over finely sampled boundary radii,
// plus the radius's Lipschitz bound over one sample).
class ExitPupilSampler::IrisCarver {
 public:
  // A dispersive lens: for the wavelength band of `options`.
  IrisCarver(const LensSystem& lens, const Iris& iris, int angle_bins, const ExitPupilOptions& options);
  // One table per set (bins 0 .. K / 2) from a circle table; `rays` counts the traced rays.
  std::vector<Table> carve(const Table& circle, std::atomic<long long>& rays) const;

 private:
  // Largest boundary radius of the iris with a corner at angle 0 over angles [a, b] (rad).
  double max_radius(double a, double b) const;

  LensSystem m_behind_stop;  // the surfaces from the stop to the rear, the stop unbounded
  int m_bins;
  std::vector<double> m_wavelengths_nm{kWavelengthD_nm};  // where the crossings are traced
  double m_period = 0;           // 2 pi / N
  double m_sample_rad = 0;       // spacing of the boundary samples
  double m_slack_mm = 0;         // Lipschitz bound of the boundary radius over one spacing
  double m_inner_mm = 0;         // below this radius every point is inside the iris, turned any way
  double m_outer_mm = 0;         // beyond it none is
  std::vector<std::vector<double>> m_range_max;  // sparse table: [level][i] = max of 2^level samples from i
};

}  // namespace lr
