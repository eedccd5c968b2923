#include "optics/iris.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>

#include "core/error.h"

namespace lr {

namespace {

constexpr double kPi = std::numbers::pi;
constexpr int kMaxBlades = 64;  // beyond, the opening is a circle to 0.1% of its radius
constexpr double kMinBladeCurvature = 1e-6;  // validate_iris_shape

std::string format_value(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

// psi - sin(psi) without the cancellation for small psi (series to psi^9: relative error
// below 1e-16 for |psi| < 0.05).
double psi_minus_sin(double psi) {
  if (std::abs(psi) >= 0.05) return psi - std::sin(psi);
  const double p2 = psi * psi;
  return psi * p2 * (1.0 / 6 - p2 * (1.0 / 120 - p2 * (1.0 / 5040 - p2 / 362880.0)));
}

// One edge of blades with circumradius R in its own frame: the edge normal along +x, its
// corners at (a, +-s). Curved: an arc of radius rho = R / c centred at (a - d, 0).
struct EdgeGeometry {
  double a = 0, s = 0;
  bool curved = false;
  double rho = 0, d = 0;
  double closest = 0;  // distance from the axis to the edge's midpoint (a + rho - d)
  // rho^2 - (a - d)^2 = R^2 + 2 a (d - a), without cancellation.
  double q = 0;
};

EdgeGeometry edge_geometry(int blades, double curvature, double circumradius) {
  EdgeGeometry g;
  const double half = kPi / blades;
  g.a = circumradius * std::cos(half);
  g.s = circumradius * std::sin(half);
  g.closest = g.a;
  if (curvature > 0) {
    g.curved = true;
    g.rho = circumradius / curvature;
    g.d = std::sqrt(std::max(0.0, g.rho * g.rho - g.s * g.s));
    // rho - d = s^2 / (rho + d): no cancellation for nearly straight blades.
    g.closest = g.a + g.s * g.s / (g.rho + g.d);
    g.q = circumradius * circumradius + 2.0 * g.a * (g.d - g.a);
  }
  return g;
}

// Counter-clockwise polygon, even-odd rule.
bool inside_polygon(std::span<const Vec2d> poly, Vec2d p) {
  bool in = false;
  for (size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const Vec2d a = poly[i], b = poly[j];
    if ((a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x) in = !in;
  }
  return in;
}

std::vector<Vec2d> star_polygon(int points, double outer, double inner) {
  std::vector<Vec2d> v;
  for (int k = 0; k < 2 * points; ++k) {
    const double angle = 0.5 * kPi + kPi * k / points;
    const double r = k % 2 ? inner : outer;
    v.push_back({r * std::cos(angle), r * std::sin(angle)});
  }
  return v;
}

__attribute__((target_clones("avx512f", "avx2", "default")))
void blade_test(int n, const double* __restrict x, const double* __restrict y, int edges,
                const double* __restrict nx, const double* __restrict ny, double apothem, double beta,
                double circumradius2, double outer2, unsigned char* __restrict inside) {
  constexpr int kChunk = 64;
  alignas(64) double limit[kChunk];
  alignas(64) unsigned char ok[kChunk];
  for (int first = 0; first < n; first += kChunk) {
    const int m = std::min(kChunk, n - first);
    const double* __restrict xs = x + first;
    const double* __restrict ys = y + first;
    for (int i = 0; i < m; ++i) {
      const double r2 = xs[i] * xs[i] + ys[i] * ys[i];
      limit[i] = apothem + beta * (circumradius2 - r2);
      ok[i] = r2 <= outer2;
    }
    for (int k = 0; k < edges; ++k) {
      const double cx = nx[k], cy = ny[k];
      for (int i = 0; i < m; ++i) ok[i] &= (cx * xs[i] + cy * ys[i] <= limit[i]);
    }
    for (int i = 0; i < m; ++i) inside[first + i] = ok[i];
  }
}

}  // namespace

void validate_iris_shape(const IrisShape& shape) {
  if (shape.blades < 0 || shape.blades == 1 || shape.blades == 2)
    throw InputError::for_option("--blades", "an iris needs at least 3 blades (0 for the circular stop), found " +
                                                 std::to_string(shape.blades));
  if (shape.blades > kMaxBlades)
    throw InputError::for_option("--blades", "at most " + std::to_string(kMaxBlades) + " blades (found " +
                                                 std::to_string(shape.blades) +
                                                 "); beyond that the opening is a circle: use 0");
  if (!std::isfinite(shape.rotation_deg))
    throw InputError::for_option("--blade-rotation", "the rotation must be a finite number of degrees");
  if (!(shape.curvature >= 0 && shape.curvature <= 1))
    throw InputError::for_option("--blade-curvature", "the curvature must lie in [0, 1] (0 straight blades, 1 a circle), found " +
                                                          format_value(shape.curvature));
  // An edge of curvature c bows out by at most s^2 c / (2 R) < R c / 2 (s: half the chord):
  // below kMinBladeCurvature less than a millionth of the opening, which no traced ray
  // resolves, while the arc radius R / c overflowed its square below about 1e-154 (issue 25:
  // a NaN stop and a wrong iris). Such a curvature is refused, not rounded to 0.
  if (shape.curvature > 0 && shape.curvature < kMinBladeCurvature)
    throw InputError::for_option("--blade-curvature", "a curvature below " + format_value(kMinBladeCurvature) +
                                                          " bows the blades by less than a millionth of the opening: give 0 "
                                                          "for straight blades, found " + format_value(shape.curvature));
}

// ---- TransmissionMask ----

TransmissionMask::TransmissionMask(int width, int height, std::vector<float> values, std::string name)
    : m_width(width), m_height(height), m_values(std::move(values)), m_name(std::move(name)) {
  if (width <= 0 || height <= 0 || m_values.size() != size_t(width) * size_t(height))
    throw InputError::for_option("--aperture-mask", m_name + ": the mask image is empty");
  for (size_t i = 0; i < m_values.size(); ++i) {
    const float v = m_values[i];
    if (!(v >= 0.0f && v <= 1.0f))
      throw InputError::for_option("--aperture-mask", m_name + ": pixel (" + std::to_string(i % size_t(width)) + ", " +
                                                          std::to_string(i / size_t(width)) + ") is " +
                                                          format_value(v) + "; transmissions must lie in [0, 1]");
  }
  // Zero wherever the stop can sample it (pixel centres within a pixel of the disk): no light.
  const double margin = 1.0 + 2.0 * std::sqrt(2.0) / std::min(width, height);
  bool any = false;
  for (int row = 0; row < height && !any; ++row)
    for (int col = 0; col < width && !any; ++col) {
      const double u = 2.0 * (col + 0.5) / width - 1.0, v = 1.0 - 2.0 * (row + 0.5) / height;
      any = u * u + v * v <= margin * margin && m_values[size_t(row) * size_t(width) + size_t(col)] > 0.0f;
    }
  if (!any)
    throw InputError::for_option("--aperture-mask",
                                 m_name + ": the mask is zero over the whole stop (its inscribed disk): no light would pass");
}

bool TransmissionMask::is_builtin(const std::string& name) {
  return name == "star" || name == "pentagon" || name == "square" || name == "gaussian";
}

const char* TransmissionMask::builtin_names() { return "star, pentagon, square, gaussian"; }

TransmissionMask TransmissionMask::make_builtin(const std::string& name) {
  constexpr int res = 256, sub = 4;
  std::vector<Vec2d> polygon;
  if (name == "star") {
    // Five-pointed star {5/2}: inner corners where the lines between outer ones cross.
    polygon = star_polygon(5, 1.0, std::cos(0.4 * kPi) / std::cos(0.2 * kPi));
  } else if (name == "pentagon") {
    polygon = star_polygon(5, 1.0, std::cos(0.2 * kPi));  // inner "corners" on the edges' midpoints
  } else if (!is_builtin(name)) {
    throw InputError::for_option("--aperture-mask", "no file and no built-in mask named " + quote_input(name) + " (built-ins: " +
                                                        builtin_names() + ")");
  }
  const bool gaussian = name == "gaussian", square = name == "square";
  const double half_side = std::sqrt(0.5);
  auto value = [&](Vec2d p) -> double {
    if (gaussian) return std::exp(-2.0 * (p.x * p.x + p.y * p.y));  // sigma = 1 / 2
    if (square) return std::abs(p.x) <= half_side && std::abs(p.y) <= half_side ? 1.0 : 0.0;
    return inside_polygon(polygon, p) ? 1.0 : 0.0;
  };
  std::vector<float> values(size_t(res) * res);
  for (int row = 0; row < res; ++row)
    for (int col = 0; col < res; ++col) {
      double sum = 0;
      for (int j = 0; j < sub; ++j)
        for (int i = 0; i < sub; ++i)
          sum += value({2.0 * (col + (i + 0.5) / sub) / res - 1.0, 1.0 - 2.0 * (row + (j + 0.5) / sub) / res});
      values[size_t(row) * res + size_t(col)] = float(sum / (sub * sub));
    }
  return TransmissionMask(res, res, std::move(values), name);
}

float TransmissionMask::transmission(double u, double v) const {
  const double px = std::clamp(0.5 * (u + 1.0) * m_width - 0.5, 0.0, double(m_width - 1));
  const double py = std::clamp(0.5 * (1.0 - v) * m_height - 0.5, 0.0, double(m_height - 1));
  const int x0 = std::min(int(px), m_width - 1), y0 = std::min(int(py), m_height - 1);
  const int x1 = std::min(x0 + 1, m_width - 1), y1 = std::min(y0 + 1, m_height - 1);
  const float fx = float(px - x0), fy = float(py - y0);
  auto at = [&](int x, int y) { return m_values[size_t(y) * size_t(m_width) + size_t(x)]; };
  const float top = at(x0, y0) + fx * (at(x1, y0) - at(x0, y0));
  const float bottom = at(x0, y1) + fx * (at(x1, y1) - at(x0, y1));
  return top + fy * (bottom - top);
}

double TransmissionMask::mean_over_disk() const {
  constexpr int n = 512;
  double sum = 0;
  long long count = 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const double u = 2.0 * (i + 0.5) / n - 1.0, v = 2.0 * (j + 0.5) / n - 1.0;
      if (u * u + v * v > 1.0) continue;
      sum += transmission(u, v);
      ++count;
    }
  return sum / double(count);
}

// ---- Iris ----

double Iris::blade_area_mm2(int blades, double curvature, double circumradius, double housing) {
  LR_CHECK(blades >= 3 && curvature >= 0 && curvature <= 1 && circumradius > 0 && housing > 0);
  const double half = kPi / blades;
  if (curvature >= 1.0) {
    const double r = std::min(circumradius, housing);
    return kPi * r * r;
  }
  const EdgeGeometry g = edge_geometry(blades, curvature, circumradius);
  if (housing <= g.closest) return kPi * housing * housing;
  // Half an edge sector: the fan from the axis to the edge, from its midpoint to its corner
  // or to where it leaves the housing (at height y_end), then the housing's sector beyond.
  double y_end = g.s, housing_angle = 0;
  if (housing < circumradius) {
    // Where the edge crosses the housing circle: for a straight edge x = a; for an arc, the
    // circles |p| = R_h and |p - (a - d, 0)| = rho meet at x = a + (R^2 - R_h^2) / (2 (d - a)).
    const double x = g.curved ? g.a + (circumradius * circumradius - housing * housing) / (2.0 * (g.d - g.a)) : g.a;
    y_end = std::sqrt(std::max(0.0, housing * housing - x * x));
    housing_angle = half - std::atan2(y_end, x);
  }
  // Fan to a straight edge: a triangle, a y / 2. To an arc (Green's theorem along
  // p = (a - d) + rho (cos psi, sin psi), psi from 0 to psi_end = asin(y_end / rho)):
  // (rho^2 (psi_end - sin psi_end) + closest y_end) / 2.
  double fan = 0.5 * g.a * y_end;
  if (g.curved) fan = 0.5 * (g.rho * g.rho * psi_minus_sin(std::asin(std::min(1.0, y_end / g.rho))) + g.closest * y_end);
  const double housing_sector = housing_angle > 0 ? 0.5 * housing * housing * housing_angle : 0.0;
  return 2.0 * blades * (fan + housing_sector);
}

Iris::Iris(const IrisShape& shape, double equivalent_diameter_mm, double housing_radius_mm,
           std::shared_ptr<const TransmissionMask> mask)
    : m_shape(shape),
      m_mask(std::move(mask)),
      m_equivalent_diameter_mm(equivalent_diameter_mm),
      m_housing_radius_mm(housing_radius_mm) {
  validate_iris_shape(shape);
  LR_CHECK(equivalent_diameter_mm > 0 && housing_radius_mm > 0 &&
           equivalent_diameter_mm <= 2.0 * housing_radius_mm * (1 + 1e-12));
  const double target = 0.25 * kPi * equivalent_diameter_mm * equivalent_diameter_mm;
  m_circumradius_mm = 0.5 * equivalent_diameter_mm;
  const int n = shape.blades;
  if (n >= 3 && shape.curvature < 1.0 && target < kPi * housing_radius_mm * housing_radius_mm * (1 - 1e-12)) {
    m_polygonal = true;
    // Unclipped, the area scales with R^2.
    const double unit_area = blade_area_mm2(n, shape.curvature, 1.0, std::numeric_limits<double>::infinity());
    double r = std::sqrt(target / unit_area);
    if (r > housing_radius_mm) {
      // Clipped by the housing: the area grows monotonically with R up to R_h / closest(1),
      // where only the housing circle is left; bisection.
      double lo = r, hi = housing_radius_mm / edge_geometry(n, shape.curvature, 1.0).closest;
      for (int it = 0; it < 200 && hi - lo > 1e-15 * hi; ++it) {
        const double mid = 0.5 * (lo + hi);
        (blade_area_mm2(n, shape.curvature, mid, housing_radius_mm) < target ? lo : hi) = mid;
      }
      r = 0.5 * (lo + hi);
    }
    m_circumradius_mm = r;
    const EdgeGeometry g = edge_geometry(n, shape.curvature, r);
    m_apothem_mm = g.a;
    m_beta_per_mm = g.curved ? 0.5 / (g.d - g.a) : 0.0;
    m_circumradius2_mm2 = r * r;
    m_first_corner_rad = 0.5 * kPi + shape.rotation_deg * kPi / 180.0;
    for (int k = 0; k < n; ++k) {
      const double angle = m_first_corner_rad + kPi * (2 * k + 1) / n;
      m_normal_x.push_back(std::cos(angle));
      m_normal_y.push_back(std::sin(angle));
    }
  } else if (n >= 3 && shape.curvature < 1.0) {
    m_circumradius_mm = housing_radius_mm;  // retracted: the open stop
  }
  m_outer_radius_mm = std::min(m_circumradius_mm, housing_radius_mm);
  m_outer_radius2_mm2 = m_outer_radius_mm * m_outer_radius_mm;
  m_inv_mask_radius = 1.0 / m_outer_radius_mm;
}

bool Iris::inside(double x, double y) const {
  const double r2 = x * x + y * y;
  if (r2 > m_outer_radius2_mm2) return false;
  if (!m_polygonal) return true;
  const double limit = m_apothem_mm + m_beta_per_mm * (m_circumradius2_mm2 - r2);
  for (size_t k = 0; k < m_normal_x.size(); ++k)
    if (m_normal_x[k] * x + m_normal_y[k] * y > limit) return false;
  return true;
}

void Iris::test_inside(int n, const double* x, const double* y, unsigned char* inside) const {
  blade_test(n, x, y, int(m_normal_x.size()), m_normal_x.data(), m_normal_y.data(), m_apothem_mm, m_beta_per_mm,
             m_circumradius2_mm2, m_outer_radius2_mm2, inside);
}

double Iris::mask_transmission(double x, double y) const {
  return m_mask ? double(m_mask->transmission(x * m_inv_mask_radius, y * m_inv_mask_radius)) : 1.0;
}

double Iris::area_mm2() const {
  if (!m_polygonal) return kPi * m_outer_radius2_mm2;
  return blade_area_mm2(m_shape.blades, m_shape.curvature, m_circumradius_mm, m_housing_radius_mm);
}

double Iris::boundary_radius_mm(double angle) const {
  if (!m_polygonal) return m_outer_radius_mm;
  const int n = m_shape.blades;
  const double sector = 2.0 * kPi / n;
  // Angle from the normal of the edge whose sector holds `angle`, in [-pi / N, pi / N].
  const double from_first_normal = angle - (m_first_corner_rad + 0.5 * sector);
  const double delta = from_first_normal - sector * std::round(from_first_normal / sector);
  const EdgeGeometry g = edge_geometry(n, m_shape.curvature, m_circumradius_mm);
  double t = g.a / std::cos(delta);
  if (g.curved) {
    // |t u - (a - d) n| = rho with u . n = cos(delta): t = (rho^2 - (a - d)^2) / (S + (d - a) cos(delta)),
    // S = sqrt(rho^2 - (a - d)^2 sin^2(delta)) (the root rationalised: no cancellation).
    const double e = g.a - g.d, sd = std::sin(delta);
    t = g.q / (std::sqrt(g.rho * g.rho - e * e * sd * sd) - e * std::cos(delta));
  }
  return std::min(t, m_housing_radius_mm);
}

std::vector<Vec2d> Iris::outline(int points) const {
  std::vector<Vec2d> out;
  const int n = m_polygonal ? m_shape.blades : 1;
  const bool exact_polygon = m_polygonal && m_shape.curvature == 0 && m_circumradius_mm <= m_housing_radius_mm;
  const int per_edge = exact_polygon ? 1 : std::max(2, points / n);
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < per_edge; ++j) {
      const double angle = m_first_corner_rad + 2.0 * kPi * (k + double(j) / per_edge) / n;
      const double r = boundary_radius_mm(angle);
      out.push_back({r * std::cos(angle), r * std::sin(angle)});
    }
  return out;
}

}  // namespace lr
