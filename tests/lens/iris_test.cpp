// The iris (issue 11): the opening's area against textbook formulas and Monte Carlo, its
// orientation and curved edges against independent geometry, the equivalent diameter, the
// batch test against the scalar one, the transmission mask, and the input errors.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "core/error.h"
#include "core/rng.h"
#include "optics/iris.h"

namespace lr {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kNoHousing = std::numeric_limits<double>::infinity();

// Fraction of uniform points of the square [-b, b]^2 inside the iris, times the square's area.
struct AreaEstimate {
  double area, std_error;
};
AreaEstimate monte_carlo_area(const Iris& iris, double b, int n, uint64_t seed) {
  Pcg32 rng(seed);
  int in = 0;
  for (int i = 0; i < n; ++i) in += iris.inside(b * (2 * rng.next_double() - 1), b * (2 * rng.next_double() - 1));
  const double p = double(in) / n, box = 4 * b * b;
  return {p * box, box * std::sqrt(p * (1 - p) / n)};
}

// Regular N-gon of circumradius R: N triangles with apex angle 2 pi / N.
double polygon_area(int n, double r) { return 0.5 * n * r * r * std::sin(2 * kPi / n); }

TEST(Iris, StraightBladeAreaIsThePolygons) {
  for (int n = 3; n <= 12; ++n) EXPECT_NEAR(Iris::blade_area_mm2(n, 0.0, 2.0, kNoHousing), polygon_area(n, 2.0), 1e-12);
}

TEST(Iris, CurvedBladeAreaIsPolygonPlusCircularSegments) {
  // Each edge adds the segment of the circle of radius R / c cut off by the chord 2 R sin(pi / N):
  // rho^2 (theta - sin theta) / 2 with theta = 2 asin(R sin(pi / N) / rho).
  for (const int n : {5, 6, 9})
    for (const double c : {0.1, 0.5, 0.9}) {
      const double r = 1.5, rho = r / c, theta = 2 * std::asin(r * std::sin(kPi / n) / rho);
      const double expected = polygon_area(n, r) + n * 0.5 * rho * rho * (theta - std::sin(theta));
      EXPECT_NEAR(Iris::blade_area_mm2(n, c, r, kNoHousing), expected, 1e-12 * expected) << n << " blades, c " << c;
    }
  // Curvature 1 is the circumscribed circle; tiny curvatures approach the polygon smoothly.
  EXPECT_NEAR(Iris::blade_area_mm2(6, 1.0, 1.0, kNoHousing), kPi, 1e-15);
  // (The segment of a flat arc: 2/3 of chord times sagitta, sagitta = s^2 / (2 rho), s = 1/2.)
  EXPECT_NEAR(Iris::blade_area_mm2(6, 1e-9, 1.0, kNoHousing), polygon_area(6, 1.0) + 6 * (2.0 / 3) * 0.125e-9, 1e-15);
  EXPECT_NEAR(Iris::blade_area_mm2(6, 1.0 - 1e-9, 1.0, kNoHousing), kPi, 1e-8);
}

TEST(Iris, ClippedAreaMatchesMonteCarloOfTheInsideTest) {
  // The analytic area (fans and housing sectors) against the fraction of random points that
  // the inside test accepts: 4 sigma, for straight and curved blades with and without the
  // housing clipping their corners.
  struct Case {
    int blades;
    double curvature, diameter, housing;
  };
  for (const Case& c : {Case{5, 0.0, 8.0, 10.0}, Case{6, 0.0, 9.5, 5.0}, Case{6, 0.6, 9.8, 5.0},
                        Case{9, 0.3, 9.9, 5.0}, Case{3, 0.0, 6.0, 4.0}, Case{7, 0.95, 7.0, 4.0}}) {
    SCOPED_TRACE(std::to_string(c.blades) + " blades, curvature " + std::to_string(c.curvature));
    const Iris iris({.blades = c.blades, .rotation_deg = 10, .curvature = c.curvature}, c.diameter, c.housing);
    EXPECT_TRUE(iris.has_blades());
    const AreaEstimate mc = monte_carlo_area(iris, iris.outer_radius_mm(), 400000, 3);
    EXPECT_NEAR(iris.area_mm2(), mc.area, 4 * mc.std_error);
    // The equivalent diameter sets the area.
    EXPECT_NEAR(iris.area_mm2(), 0.25 * kPi * c.diameter * c.diameter, 1e-9 * iris.area_mm2());
  }
}

TEST(Iris, EquivalentDiameterGivesTheCirclesArea) {
  // Unclipped: R = (D / 2) sqrt(pi / (N sin(2 pi / N) / 2)) for straight blades.
  const Iris hexagon({.blades = 6}, 4.0, 10.0);
  EXPECT_NEAR(hexagon.circumradius_mm(), 2.0 * std::sqrt(kPi / (3.0 * std::sin(kPi / 3))), 1e-12);
  EXPECT_NEAR(hexagon.area_mm2(), 4.0 * kPi, 1e-12);
  EXPECT_EQ(hexagon.outer_radius_mm(), hexagon.circumradius_mm());
  // At the fully open diameter the blades are retracted: the open circle.
  const Iris open({.blades = 6}, 10.0, 5.0);
  EXPECT_FALSE(open.has_blades());
  EXPECT_EQ(open.outer_radius_mm(), 5.0);
  // Close to it, the corners are in the housing and R grows past R_h.
  const Iris nearly({.blades = 6}, 9.99, 5.0);
  EXPECT_TRUE(nearly.has_blades());
  EXPECT_GT(nearly.circumradius_mm(), 5.0);
  EXPECT_EQ(nearly.outer_radius_mm(), 5.0);
  // The circular stop and curvature 1 are the circle of diameter D.
  for (const IrisShape s : {IrisShape{}, IrisShape{.blades = 5, .curvature = 1.0}}) {
    const Iris circle(s, 3.0, 5.0);
    EXPECT_FALSE(circle.has_blades());
    EXPECT_EQ(circle.outer_radius_mm(), 1.5);
    EXPECT_TRUE(circle.inside(0, 1.5 * (1 - 1e-12)));
    EXPECT_FALSE(circle.inside(0, 1.5 * (1 + 1e-12)));
  }
}

TEST(Iris, CornerUpAtRotationZeroAndTurnsCounterClockwise) {
  for (const int n : {5, 6, 9})
    for (const double rotation : {0.0, 15.0, -40.0}) {
      SCOPED_TRACE(std::to_string(n) + " blades at " + std::to_string(rotation) + " deg");
      const Iris iris({.blades = n, .rotation_deg = rotation}, 4.0, 10.0);
      const double r = iris.circumradius_mm();
      const double a = r * std::cos(kPi / n);  // apothem
      for (int k = 0; k < n; ++k) {
        // Corner k at 90 deg + rotation + k 360 / N: inside just short of it, outside just beyond.
        const double corner = kPi / 2 + rotation * kPi / 180 + 2 * kPi * k / n;
        EXPECT_TRUE(iris.inside(0.999 * r * std::cos(corner), 0.999 * r * std::sin(corner)));
        EXPECT_FALSE(iris.inside(1.001 * r * std::cos(corner), 1.001 * r * std::sin(corner)));
        // Edge midpoints half a sector further on, at the apothem.
        const double mid = corner + kPi / n;
        EXPECT_TRUE(iris.inside(0.999 * a * std::cos(mid), 0.999 * a * std::sin(mid)));
        EXPECT_FALSE(iris.inside(1.001 * a * std::cos(mid), 1.001 * a * std::sin(mid)));
      }
      EXPECT_NEAR(iris.first_corner_rad(), kPi / 2 + rotation * kPi / 180, 1e-15);
    }
}

TEST(Iris, CurvedEdgeIsTheArcThroughTwoCorners) {
  // The arc of radius R / c through corners (a, +-s) in the edge's frame bulges by the
  // sagitta rho - sqrt(rho^2 - s^2) beyond the chord at its middle.
  const int n = 6;
  const double c = 0.5;
  const Iris iris({.blades = n, .curvature = c}, 4.0, 10.0);
  const double r = iris.circumradius_mm(), rho = r / c, s = r * std::sin(kPi / n), a = r * std::cos(kPi / n);
  const double mid = kPi / 2 + kPi / n;  // direction of edge 0's middle
  const double bulge = a + rho - std::sqrt(rho * rho - s * s);
  EXPECT_TRUE(iris.inside((bulge - 1e-9) * std::cos(mid), (bulge - 1e-9) * std::sin(mid)));
  EXPECT_FALSE(iris.inside((bulge + 1e-9) * std::cos(mid), (bulge + 1e-9) * std::sin(mid)));
  EXPECT_NEAR(iris.boundary_radius_mm(mid), bulge, 1e-12);
  // Points of the arc between the corners, from its centre (a - d) n: on the boundary.
  const double d = std::sqrt(rho * rho - s * s);
  for (const double t : {-0.9, -0.5, 0.2, 0.7}) {
    const double psi = t * std::asin(s / rho);
    const double lx = a - d + rho * std::cos(psi), ly = rho * std::sin(psi);  // edge frame: normal along +x
    const double angle = mid + std::atan2(ly, lx);
    EXPECT_NEAR(iris.boundary_radius_mm(angle), std::hypot(lx, ly), 1e-12);
  }
}

TEST(Iris, BoundaryRadiusAgreesWithTheInsideTest) {
  Pcg32 rng(5);
  for (const IrisShape s : {IrisShape{.blades = 5, .rotation_deg = 7}, IrisShape{.blades = 8, .curvature = 0.4},
                            IrisShape{.blades = 6, .curvature = 0.8}})
    for (const double housing : {10.0, 2.1}) {
      const Iris iris(s, 4.0, housing);
      for (int i = 0; i < 2000; ++i) {
        const double angle = 2 * kPi * rng.next_double(), r = iris.boundary_radius_mm(angle);
        EXPECT_TRUE(iris.inside((1 - 1e-9) * r * std::cos(angle), (1 - 1e-9) * r * std::sin(angle)));
        EXPECT_FALSE(iris.inside((1 + 1e-9) * r * std::cos(angle), (1 + 1e-9) * r * std::sin(angle)));
      }
    }
}

TEST(Iris, BatchTestEqualsScalarTest) {
  Pcg32 rng(9);
  for (const IrisShape s : {IrisShape{}, IrisShape{.blades = 5, .rotation_deg = 33}, IrisShape{.blades = 9, .curvature = 0.7}}) {
    const Iris iris(s, 4.0, 2.1);
    const int n = 150;  // more than one chunk of 64, not a multiple of it
    std::vector<double> x(n), y(n);
    std::vector<unsigned char> in(n);
    for (int i = 0; i < n; ++i) x[i] = 5 * rng.next_double() - 2.5, y[i] = 5 * rng.next_double() - 2.5;
    iris.test_inside(n, x.data(), y.data(), in.data());
    int inside = 0;
    for (int i = 0; i < n; ++i) {
      EXPECT_EQ(bool(in[i]), iris.inside(x[i], y[i])) << i;
      inside += in[i];
    }
    EXPECT_GT(inside, 20);
    EXPECT_LT(inside, n - 20);
  }
}

TEST(Iris, RejectsBadShapes) {
  for (const int blades : {-1, 1, 2, 65}) EXPECT_THROW(validate_iris_shape({.blades = blades}), InputError) << blades;
  for (const double c : {-0.1, 1.1, std::nan("")}) EXPECT_THROW(validate_iris_shape({.blades = 6, .curvature = c}), InputError);
  EXPECT_THROW(validate_iris_shape({.blades = 6, .rotation_deg = std::numeric_limits<double>::infinity()}), InputError);
  EXPECT_NO_THROW(validate_iris_shape({.blades = 3, .rotation_deg = -720, .curvature = 1}));
  try {
    validate_iris_shape({.blades = 2});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("--blades: ", 0), 0u) << e.what();
  }
}

TEST(TransmissionMask, BilinearBetweenPixelCentresRowZeroAtTheTop) {
  // 2 x 2: top row 0, 1; bottom row 0.5, 0. Pixel centres at u, v = +-1/2.
  const TransmissionMask m(2, 2, {0.0f, 1.0f, 0.5f, 0.0f}, "test");
  EXPECT_FLOAT_EQ(m.transmission(-0.5, 0.5), 0.0f);
  EXPECT_FLOAT_EQ(m.transmission(0.5, 0.5), 1.0f);   // top right
  EXPECT_FLOAT_EQ(m.transmission(-0.5, -0.5), 0.5f);  // bottom left
  EXPECT_FLOAT_EQ(m.transmission(0.0, 0.0), 0.375f);
  EXPECT_FLOAT_EQ(m.transmission(0.0, 0.5), 0.5f);
  EXPECT_FLOAT_EQ(m.transmission(0.9, 0.9), 1.0f);  // clamped beyond the outer pixel centres
  const TransmissionMask half(3, 5, std::vector<float>(15, 0.5f), "half");
  EXPECT_FLOAT_EQ(half.transmission(0.3, -0.7), 0.5f);
  EXPECT_NEAR(half.mean_over_disk(), 0.5, 1e-12);
}

TEST(TransmissionMask, MapsOntoTheOpeningsOuterCircle) {
  // Left half opaque (u < 0, -x seen from the film), right half clear.
  std::vector<float> v(64 * 64);
  for (int row = 0; row < 64; ++row)
    for (int col = 0; col < 64; ++col) v[size_t(row) * 64 + size_t(col)] = col < 32 ? 0.0f : 1.0f;
  const Iris iris({}, 4.0, 10.0, std::make_shared<const TransmissionMask>(64, 64, v, "half"));
  EXPECT_EQ(iris.mask_transmission(-1.9, 0.0), 0.0);
  EXPECT_EQ(iris.mask_transmission(1.9, 1.0), 1.0);
  EXPECT_EQ(Iris({}, 4.0, 10.0).mask_transmission(-1.9, 0.0), 1.0);
}

TEST(TransmissionMask, BuiltinsCoverTheirAnalyticShare) {
  // Mean over the disk = the shape's area / pi (Monte Carlo-free: the shapes' areas).
  const double pentagon = 2.5 * std::sin(0.4 * kPi) / kPi;
  const double inner = std::cos(0.4 * kPi) / std::cos(0.2 * kPi);
  const double star = 5 * inner * std::sin(0.2 * kPi) / kPi;  // 10 triangles R r sin(36 deg) / 2
  const double square = 2 / kPi;
  const double gaussian = 0.5 * (1 - std::exp(-2.0));  // integral of exp(-2 r^2) 2 r dr over [0, 1]
  EXPECT_NEAR(TransmissionMask::make_builtin("pentagon").mean_over_disk(), pentagon, 3e-3);
  EXPECT_NEAR(TransmissionMask::make_builtin("star").mean_over_disk(), star, 3e-3);
  EXPECT_NEAR(TransmissionMask::make_builtin("square").mean_over_disk(), square, 3e-3);
  EXPECT_NEAR(TransmissionMask::make_builtin("gaussian").mean_over_disk(), gaussian, 3e-3);
  // The star's top point is clear, the space between its two upper points is not.
  const TransmissionMask s = TransmissionMask::make_builtin("star");
  EXPECT_EQ(s.transmission(0.0, 0.9), 1.0f);
  EXPECT_EQ(s.transmission(0.0, -0.9), 0.0f);
  EXPECT_EQ(s.transmission(0.0, 0.0), 1.0f);
  EXPECT_THROW(TransmissionMask::make_builtin("hexagon"), InputError);
}

TEST(TransmissionMask, RejectsValuesOutsideZeroOneAndOpaqueMasks) {
  EXPECT_THROW(TransmissionMask(2, 1, {0.5f, 1.5f}, "a"), InputError);
  EXPECT_THROW(TransmissionMask(2, 1, {0.5f, std::nanf("")}, "a"), InputError);
  EXPECT_THROW(TransmissionMask(2, 1, {0.5f, -0.1f}, "a"), InputError);
  EXPECT_THROW(TransmissionMask(2, 2, {0, 0, 0, 0}, "zero"), InputError);
  EXPECT_THROW(TransmissionMask(0, 0, {}, "empty"), InputError);
  // Clear only in the corners, outside the disk the stop samples: no light either.
  std::vector<float> corners(100 * 100, 0.0f);
  corners[0] = corners[99] = corners[9900] = corners[9999] = 1.0f;
  EXPECT_THROW(TransmissionMask(100, 100, corners, "corners"), InputError);
  try {
    TransmissionMask(2, 2, {0, 0, 0, 0}, "zero.png");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("--aperture-mask: zero.png: ", 0), 0u) << e.what();
  }
}

}  // namespace
}  // namespace lr
