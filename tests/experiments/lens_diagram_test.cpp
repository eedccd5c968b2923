// Lens drawings and charts (issue 5): geometry of the outlines, and the chart numbers
// against closed forms and the reference values of ../shared/reference-lenses/README.md.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "lens_files/lens_file.h"
#include "lens_tools/lens_diagram.h"
#include "lens_tools/lens_plots.h"
#include "lens_tools/svg.h"
#include "optics/lens_analysis.h"
#include "optics/lens_system.h"

namespace lr {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

LensSystem open_shipped(const std::string& name, double film_mm) {
  return LensSystem(load_lens_file(resolve_lens_path(name)), film_mm);
}

// A lens that is only an aperture stop of the given diameter, film_mm in front of the film.
LensSystem make_bare_stop(double diameter_mm, double film_mm) {
  LensPrescription p;
  p.path = p.name = "bare-stop";
  LensSurfaceSpec stop;
  stop.aperture_diameter_mm = diameter_mm;
  stop.is_stop = true;
  stop.source_line = 1;
  p.surfaces.push_back(stop);
  p.stop_index = 0;
  return LensSystem(p, film_mm);
}

TEST(LensDiagram, SurfaceSagFollowsTheSphere) {
  // R = +50 (centre toward the film): at height 30 the cap is 50 - 40 = 10 mm nearer the film.
  LensSystem::Surface convex{.vertex_z_mm = 100, .radius_mm = 50, .shape = SurfaceShape::from_radius(50),
                             .ior_behind = 1.5, .ior_in_front = 1, .aperture_radius_mm = 30, .is_stop = false};
  EXPECT_NEAR(surface_z_at_height_mm(convex, 30), 90.0, 1e-12);
  EXPECT_NEAR(surface_z_at_height_mm(convex, -30), 90.0, 1e-12);
  LensSystem::Surface concave = convex;
  concave.radius_mm = -50;
  concave.shape = SurfaceShape::from_radius(-50);
  EXPECT_NEAR(surface_z_at_height_mm(concave, 30), 110.0, 1e-12);
  LensSystem::Surface flat = convex;
  flat.radius_mm = 0;
  flat.shape = SurfaceShape::from_radius(0);
  EXPECT_EQ(surface_z_at_height_mm(flat, 30), 100.0);
}

TEST(LensDiagram, DoubleGaussHasSixGlassElementsWithCementedPairs) {
  const LensSystem lens = open_shipped("dgauss.50mm", 36.36);
  const auto elements = compute_element_outlines(lens);
  // MLD p.312: six elements, two cemented doublets (rows 3-4-5 and 7-8-9 of the table).
  ASSERT_EQ(elements.size(), 6u);
  const int expected[6][2] = {{0, 1}, {2, 3}, {3, 4}, {6, 7}, {7, 8}, {9, 10}};
  for (size_t i = 0; i < 6; ++i) {
    EXPECT_EQ(elements[i].front_surface, expected[i][0]);
    EXPECT_EQ(elements[i].rear_surface, expected[i][1]);
  }
  EXPECT_NEAR(elements[0].ior, 1.67, 1e-12);
  // The first outline starts on the front cap at its lower rim: R = 29.475, semi-aperture 12.6.
  const auto& s0 = lens.surfaces()[0];
  const double sag = 29.475 - std::sqrt(29.475 * 29.475 - 12.6 * 12.6);
  EXPECT_NEAR(elements[0].points.front().x, s0.vertex_z_mm - sag, 1e-9);
  EXPECT_NEAR(elements[0].points.front().y, -12.6, 1e-12);
}

TEST(LensDiagram, FanRaysStartOnTheFilmAndReachTheRearSurface) {
  const LensSystem lens = open_shipped("dgauss.50mm", 36.36);
  const auto fan = trace_meridional_fan(lens, 8.0, 9);
  ASSERT_EQ(fan.size(), 9u);
  const int rear = int(lens.surfaces().size()) - 1;
  for (const DrawnRay& r : fan) {
    EXPECT_EQ(r.film_point.y, 8.0);
    ASSERT_FALSE(r.path.empty());
    // Aimed inside the rear clear aperture, so the first hit is the rear surface, passed.
    EXPECT_EQ(r.path.front().surface, rear);
    EXPECT_EQ(r.path.front().fate, RayFate::Passed);
  }
  // The axial ray of the on-axis fan goes straight through.
  const auto axial = trace_meridional_fan(lens, 0.0, 3);
  EXPECT_TRUE(axial[1].outcome.passed());
  EXPECT_NEAR(axial[1].exit.direction.z, 1.0, 1e-12);
}

TEST(LensPlots, BareStopIrradianceMatchesTheDiskViewFactor) {
  // A uniformly radiating (L = 1) disk of radius a at distance d gives, at a point of a
  // parallel plane at distance x from its axis,
  //   E(x) = pi/2 [1 - (d^2 + x^2 - a^2) / sqrt((d^2 + x^2 + a^2)^2 - 4 a^2 x^2)].
  const double a = 10, d = 40;
  const LensSystem lens = make_bare_stop(2 * a, d);
  const auto ri = compute_relative_illumination(lens, 30.0, 7, 200);
  const auto exact = [&](double x) {
    const double s = d * d + x * x;
    return 0.5 * std::numbers::pi * (1 - (s - a * a) / std::sqrt((s + a * a) * (s + a * a) - 4 * a * a * x * x));
  };
  for (size_t i = 0; i < ri.film_radius_mm.size(); ++i) {
    const double x = ri.film_radius_mm[i];
    EXPECT_NEAR(ri.irradiance[i], exact(x), 0.005 * exact(0)) << "x = " << x;
    EXPECT_NEAR(ri.relative[i], exact(x) / exact(0), 0.01) << "x = " << x;
  }
  EXPECT_EQ(ri.relative[0], 1.0);
}

TEST(LensPlots, DoubleGaussIlluminationFallsMonotonicallyFromTheCentre) {
  const LensSystem lens = open_shipped("dgauss.50mm", 36.36);
  const auto ri = compute_relative_illumination(lens, 17.5, 15, 120);
  EXPECT_EQ(ri.relative[0], 1.0);
  for (size_t i = 1; i < ri.relative.size(); ++i) {
    EXPECT_LE(ri.relative[i], ri.relative[i - 1] + 1e-3) << "r = " << ri.film_radius_mm[i];
    EXPECT_GE(ri.relative[i], 0.0);
  }
  // Fully open, the corner of a 35 mm diagonal is clearly vignetted.
  EXPECT_LT(ri.relative.back(), 0.8);
  // The centre sees the exit pupil: E = pi sin^2(u') for a circular pupil, here limited by
  // row 3 (README: real-ray bundle 18.51 mm across at the rear vertex plane, 36.36 mm away).
  const double half_angle = std::atan(0.5 * 18.51 / 36.36);
  EXPECT_NEAR(ri.irradiance[0], std::numbers::pi * std::pow(std::sin(half_angle), 2), 0.03 * ri.irradiance[0]);
}

TEST(LensPlots, ChiefRayCrossesTheStopCentre) {
  const LensSystem lens = open_shipped("dgauss.50mm", 36.36);
  for (double deg : {1.0, 10.0, 18.0}) {
    const auto chief = find_chief_ray(lens, deg * kDeg);
    ASSERT_TRUE(chief.has_value()) << deg;
    EXPECT_NEAR(std::atan2(-chief->direction.y, -chief->direction.z), deg * kDeg, 1e-9);
    std::vector<LensHit> path;
    ASSERT_TRUE(lens.trace_from_scene(*chief, nullptr, &path).passed());
    for (const LensHit& h : path)
      if (h.surface == lens.stop_index()) {
        EXPECT_NEAR(std::hypot(h.point.x, h.point.y), 0.0, 1e-6) << deg;
      }
  }
  EXPECT_FALSE(find_chief_ray(lens, 60 * kDeg).has_value());
}

TEST(LensPlots, RealChiefRayHeightIsParaxialNearTheAxis) {
  const LensSystem lens = open_shipped("dgauss.50mm", 36.36);
  const auto cr = compute_chief_ray_distortion(lens, 17.5, 41);
  ASSERT_EQ(cr.field_angle_deg.size(), 41u);
  EXPECT_NEAR(cr.real_height_mm[0], 0.0, 1e-9);
  for (size_t i = 1; i < cr.field_angle_deg.size(); ++i) {
    if (cr.field_angle_deg[i] > 2.0) break;
    // EFL 50.358 mm (README's independent paraxial trace): h = f tan(theta) near the axis.
    const double expected = 50.358 * std::tan(cr.field_angle_deg[i] * kDeg);
    EXPECT_NEAR(cr.real_height_mm[i], expected, 0.002 * expected) << cr.field_angle_deg[i];
  }
  // The double Gauss is well corrected: |distortion| stays small over the field.
  for (double pct : cr.distortion_percent) EXPECT_LT(std::abs(pct), 5.0);
  // The field ends where the chief ray reaches the film corner (17.5 mm) or stops passing.
  EXPECT_LE(cr.real_height_mm.back(), 17.5 + 1e-6);
}

TEST(LensPlots, FisheyeChiefRaysShowStrongBarrelDistortion) {
  const LensSystem lens = open_shipped("fisheye.10mm", 23.2);
  const auto cr = compute_chief_ray_distortion(lens, 17.5, 31);
  ASSERT_FALSE(cr.field_angle_deg.empty());
  // "155.9 degree field" (MLD): the chief rays reach beyond 70 degrees...
  EXPECT_GT(cr.field_angle_deg.back(), 70.0);
  // ...onto a film far smaller than f tan(theta) would need (barrel distortion).
  for (size_t i = 0; i < cr.field_angle_deg.size(); ++i)
    if (cr.field_angle_deg[i] > 60) {
      EXPECT_LT(cr.distortion_percent[i], -30.0) << cr.field_angle_deg[i];
    }
}

TEST(LensPlots, FocusChartPassesTheReferenceFocus) {
  const LensSystem lens = open_shipped("dgauss.50mm", 36.36);
  const Chart chart = make_focus_chart(lens);
  ASSERT_EQ(chart.series.size(), 2u);
  const auto& s = chart.series[0];
  ASSERT_GE(s.x.size(), 10u);
  for (size_t i = 1; i < s.x.size(); ++i) {
    EXPECT_GT(s.x[i], s.x[i - 1]);
    EXPECT_LT(s.y[i], s.y[i - 1]);  // a longer film distance focuses nearer
  }
  // DESIGN.md §4: film 36.362 mm focuses 10 m from the film plane. Interpolate in 1/distance.
  size_t k = 1;
  while (k < s.x.size() && s.x[k] < 36.362) ++k;
  ASSERT_LT(k, s.x.size());
  const double t = (36.362 - s.x[k - 1]) / (s.x[k] - s.x[k - 1]);
  const double inv = (1 - t) / s.y[k - 1] + t / s.y[k];
  EXPECT_NEAR(1 / inv, 10.0, 0.1);
  // The paraxial thick-lens curve agrees with the lens's own focusing near the axis.
  for (size_t i = 0; i < s.x.size(); ++i) EXPECT_NEAR(chart.series[1].y[i], s.y[i], 0.01 * s.y[i]);
}

TEST(Svg, EscapesMarkupInText) {
  EXPECT_EQ(escape_xml("a<b & \"c\" 'd' >"), "a&lt;b &amp; &quot;c&quot; &apos;d&apos; &gt;");
  SvgWriter svg(10, 10, "t<&>");
  svg.text({1, 1}, "x < y & z", "");
  const std::string doc = svg.finish();
  EXPECT_NE(doc.find("<title>t&lt;&amp;&gt;</title>"), std::string::npos);
  EXPECT_NE(doc.find(">x &lt; y &amp; z</text>"), std::string::npos);
  // Bytes XML 1.0 forbids (C0 controls, even as references), C1 controls and invalid UTF-8
  // in a file declared UTF-8 are shown as \xNN (issue 25); UTF-8 text stays.
  EXPECT_EQ(escape_xml("t\x1b]0;x\x07 \x1b[2J\n\xc2\x9b\xe9 \xc3\xa9"),
            "t\\x1b]0;x\\x07 \\x1b[2J\\x0a\\xc2\\x9b\\xe9 \xc3\xa9");
  EXPECT_EQ(escape_xml(std::string("a\0b", 3)), "a\\x00b");
  // A file name as an href: one relative path, whatever its bytes.
  EXPECT_EQ(escape_uri_path("my plot#1?%.png"), "my%20plot%231%3F%25.png");
  EXPECT_EQ(escape_uri_path("a\x1b\"<.png"), "a%1B%22%3C.png");
  EXPECT_EQ(format_number(-0.0001, 3), "0");
  EXPECT_EQ(format_number(2.50, 3), "2.5");
}

}  // namespace
}  // namespace lr
