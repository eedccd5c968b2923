// The aperture stop's shape and transmission (issue 11): the circle that Kolb et al. 1995
// trace, or an iris of N straight or curved blades, optionally times a transmission mask.
//
// Frame: the stop plane in lens-frame x, y (mm, origin on the axis). Seen from the film,
// looking toward the scene, +x is right and +y up; angles run counter-clockwise from +x.
//
// Blades. N >= 3 blades bound a regular N-gon of circumradius R whose corners sit at angles
// 90 deg + rotation + k 360 / N (rotation 0: one corner straight up). Curvature c in [0, 1]:
// each edge is the circular arc through its two corners, bulging outward, of curvature c / R
// (radius R / c): c = 0 the straight polygon, c = 1 the circle of radius R. The blades sit
// in the housing, the disk of the fully open stop (radius R_h), so the opening is the blade
// shape clipped by that disk.
//
// Size. `--aperture D` (or the D that `--fstop` implies) gives the iris the area of the
// circle of diameter D, pi D^2 / 4, so that exposure follows the f-number (the film
// irradiance at the centre is the stop's area times a factor that, for a small stop, does
// not depend on its shape). D is the iris's equivalent diameter; R follows from the
// analytic area (area_mm2), with the housing clip: as D approaches the fully open diameter
// 2 R_h the corners disappear into the housing, and at 2 R_h the blades are retracted and
// the stop is the open circle.
//
// Inside test (per ray, no trigonometry): with r^2 = x^2 + y^2, apothem a = R cos(pi / N),
// half chord s = R sin(pi / N) and n_k the outward unit normal of edge k, the arc of edge k
// is the boundary of the disk of radius rho = R / c centred at (a - d) n_k, d = sqrt(rho^2 -
// s^2); |p - (a - d) n_k|^2 <= rho^2 rearranges (using s^2 + a^2 = R^2) to the half-plane
//   n_k . p <= a + beta (R^2 - r^2),   beta = 1 / (2 (d - a)),
// beta = 0 for straight blades. The opening is the intersection of these N disks (or
// half-planes) and the housing disk: r^2 <= min(R, R_h)^2 (the blade shape lies inside the
// circle of radius R, which it touches at the corners).
//
// Mask. A grid of transmissions in [0, 1], row 0 at the top, mapped onto the square
// circumscribing the opening's outer circle (radius min(R, R_h); for a circular stop the
// disk of diameter D), sampled bilinearly between pixel centres. It multiplies the ray's
// weight; it does not block rays (fates and exit-pupil tables follow the shape only).
#pragma once
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "core/vec.h"

namespace lr {

// What the user asks for (--blades, --blade-rotation, --blade-curvature).
struct IrisShape {
  int blades = 0;             // 0: a circular stop; else >= 3
  double rotation_deg = 0;    // counter-clockwise seen from the film; 0 = a corner straight up
  double curvature = 0;       // 0 straight blades ... 1 circle
  bool operator==(const IrisShape&) const = default;
};

// Throws InputError (--blades, --blade-rotation, --blade-curvature) for blades 1, 2 or < 0,
// a non-finite rotation, or a curvature outside [0, 1] or in (0, 1e-6) (below, the blades bow
// by less than a millionth of the opening).
void validate_iris_shape(const IrisShape& shape);

// Transmission over the stop, a grey image (--aperture-mask FILE) or a built-in.
class TransmissionMask {
 public:
  // `values`: width * height transmissions, row-major, row 0 at the top (+y seen from the
  // film), column 0 at -x. Throws InputError::for_option("--aperture-mask", ...) naming
  // `name` for a value outside [0, 1] (or not finite) and for a mask that is zero over the
  // whole disk it is mapped onto (no light would pass).
  TransmissionMask(int width, int height, std::vector<float> values, std::string name);
  // "star" (five-pointed, corner up), "pentagon" (corner up), "square" (inscribed in the
  // disk, sides horizontal and vertical), "gaussian" (exp(-r^2 / (2 sigma^2)), sigma = half
  // the disk's radius): procedural, 256 x 256, each pixel the mean of 4 x 4 sub-samples.
  static TransmissionMask make_builtin(const std::string& name);
  static bool is_builtin(const std::string& name);
  static const char* builtin_names();  // "star, pentagon, square, gaussian"

  // (u, v) in [-1, 1]^2: +u right, +v up, seen from the film; bilinear between pixel
  // centres, clamped to the edge pixels.
  float transmission(double u, double v) const;
  // Mean transmission over the unit disk (the exposure factor of a mask on a circular stop).
  double mean_over_disk() const;
  const std::string& name() const { return m_name; }
  int width() const { return m_width; }
  int height() const { return m_height; }

 private:
  int m_width = 0, m_height = 0;
  std::vector<float> m_values;
  std::string m_name;
};

class Iris {
 public:
  // Throws as validate_iris_shape. equivalent_diameter_mm in (0, 2 housing_radius_mm].
  Iris(const IrisShape& shape, double equivalent_diameter_mm, double housing_radius_mm,
       std::shared_ptr<const TransmissionMask> mask = nullptr);

  // Inside the opening (the ray passes the stop). Half-plane tests only.
  bool inside(double x_mm, double y_mm) const;
  // The mask's transmission at a point inside the opening (1 without a mask).
  double mask_transmission(double x_mm, double y_mm) const;
  // For n points: inside[i] = inside(x[i], y[i]) (vectorised across points).
  void test_inside(int n, const double* x_mm, const double* y_mm, unsigned char* inside) const;

  const IrisShape& shape() const { return m_shape; }
  const TransmissionMask* mask() const { return m_mask.get(); }
  std::shared_ptr<const TransmissionMask> shared_mask() const { return m_mask; }
  // Blades that show: false for a circular stop, curvature 1, or blades retracted into the
  // housing (equivalent diameter = the fully open one).
  bool has_blades() const { return m_polygonal; }
  double equivalent_diameter_mm() const { return m_equivalent_diameter_mm; }
  double housing_radius_mm() const { return m_housing_radius_mm; }
  double circumradius_mm() const { return m_circumradius_mm; }  // R (D / 2 for a circle)
  double outer_radius_mm() const { return m_outer_radius_mm; }  // min(R, R_h): the opening's bounding circle
  double area_mm2() const;                                      // exact, = pi D^2 / 4 up to rounding
  // Distance from the axis to the opening's edge in direction angle_rad (lens frame).
  double boundary_radius_mm(double angle_rad) const;
  // The angle (rad) of corner 0; corners repeat every 2 pi / blades.
  double first_corner_rad() const { return m_first_corner_rad; }
  // Points around the opening's edge, counter-clockwise, for drawings and plots.
  std::vector<Vec2d> outline(int points) const;

  // Area (mm^2) of blades of circumradius R clipped by the housing disk of radius R_h:
  // per edge sector, the fan from the axis to the edge (triangle plus circular segment for
  // curved blades) up to where the edge leaves the housing, plus the housing's circular
  // sector beyond (Green's theorem along each piece).
  static double blade_area_mm2(int blades, double curvature, double circumradius_mm, double housing_radius_mm);

 private:
  IrisShape m_shape;
  std::shared_ptr<const TransmissionMask> m_mask;
  bool m_polygonal = false;
  double m_equivalent_diameter_mm = 0, m_housing_radius_mm = 0;
  double m_circumradius_mm = 0, m_outer_radius_mm = 0, m_outer_radius2_mm2 = 0;
  double m_first_corner_rad = 0;
  // Inside test constants: n_k . p <= m_apothem + m_beta (R^2 - r^2).
  double m_apothem_mm = 0, m_beta_per_mm = 0, m_circumradius2_mm2 = 0;
  std::vector<double> m_normal_x, m_normal_y;
  double m_inv_mask_radius = 0;  // 1 / outer radius: stop point -> mask (u, v)
};

}  // namespace lr
