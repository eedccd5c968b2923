// Bokeh (issue 11), measured from rendered images: a small emitter far behind the plane of
// focus renders as the iris's N-gon, with the vertex count, orientation and size that
// tracing light from the emitter through the lens predicts (trace_from_scene: the marginal
// rays of the defocus, mirrored and rotated by the lens as it does); at the field edge it is
// the polygon clipped by the barrel (cat's eye), the same with rear-element sampling; the
// exposure at the film centre follows the iris's analytic area; a mask of 0.5 halves it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <memory>
#include <numbers>
#include <vector>

#include "camera/camera_factory.h"
#include "core/rng.h"
#include "core/sampling.h"
#include "lens_files/lens_file.h"
#include "optics/lens_analysis.h"
#include "pupils/exit_pupil.h"
#include "render/renderer.h"
#include "scene/accel.h"
#include "support/lens_estimates.h"
#include "test_scenes.h"

namespace lr {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kEmitterDistanceM = 20.0, kEmitterRadiusM = 0.05, kFocusM = 0.5;

std::shared_ptr<LensSystem> bokeh_lens(const IrisShape& iris, double f_number,
                                       std::shared_ptr<const TransmissionMask> mask = nullptr) {
  auto lens = std::make_shared<LensSystem>(load_lens_file("lenses/dgauss.dat"), 50.0);
  lens->set_film_distance_mm(film_distance_for_focus(*lens, kFocusM));
  lens->set_stop_diameter_mm(stop_diameter_for_f_number(*lens, f_number));
  lens->set_iris(iris, std::move(mask));
  return lens;
}

// A luminance image with pixel (x, y) at row y from the top.
struct Grey {
  int width = 0, height = 0;
  std::vector<double> v;
  double& at(int x, int y) { return v[size_t(y) * size_t(width) + size_t(x)]; }
  double at(int x, int y) const { return v[size_t(y) * size_t(width) + size_t(x)]; }
};

Grey grey_of(const ImageRgb& img) {
  Grey g{img.width, img.height, std::vector<double>(img.pixels.size())};
  for (size_t i = 0; i < img.pixels.size(); ++i) g.v[i] = (img.pixels[i].x + img.pixels[i].y + img.pixels[i].z) / 3.0;
  return g;
}

// The spot's outline by angle around its centroid, from the image alone: in each of 120
// wedges the lit area A (sum of the values / the mean value of the spot's inner half) gives
// the radius r = sqrt(2 A / wedge angle), robust to per-pixel noise. Angles counter-
// clockwise with y up (the image as seen). The N-fold harmonic of r(theta) gives the vertex
// count (the strongest of 3..12) and the corners' angle, mod 2 pi / N.
struct Spot {
  double cx = 0, cy = 0;  // centroid, raster pixels
  double mean_radius_px = 0, area_px2 = 0;
  int vertices = 0;
  double corner_rad = 0;  // one corner's angle, in [0, 2 pi / vertices)
  double harmonic_ratio = 0;  // |c_N| / the next strongest harmonic in 3..12
  std::vector<double> radius_px;  // by wedge, from -pi
};

Spot measure_spot(const Grey& g) {
  Spot s;
  double total = 0;
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) {
      total += g.at(x, y);
      s.cx += g.at(x, y) * (x + 0.5);
      s.cy += g.at(x, y) * (y + 0.5);
    }
  s.cx /= total, s.cy /= total;
  double r2 = 0;
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) r2 += g.at(x, y) * (std::pow(x + 0.5 - s.cx, 2) + std::pow(y + 0.5 - s.cy, 2));
  const double rough_radius = std::sqrt(2 * r2 / total);  // a uniform disk: <r^2> = R^2 / 2
  double inner_sum = 0;
  int inner_count = 0;
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x)
      if (std::hypot(x + 0.5 - s.cx, y + 0.5 - s.cy) < 0.5 * rough_radius) inner_sum += g.at(x, y), ++inner_count;
  const double level = inner_sum / inner_count;
  constexpr int wedges = 120;
  std::vector<double> area(wedges, 0.0);
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) {
      const double theta = std::atan2(-(y + 0.5 - s.cy), x + 0.5 - s.cx);
      const int w = std::clamp(int(std::floor((theta + kPi) / (2 * kPi) * wedges)), 0, wedges - 1);
      area[size_t(w)] += g.at(x, y) / level;
    }
  std::vector<double> radius(wedges), theta(wedges);
  for (int w = 0; w < wedges; ++w) {
    radius[size_t(w)] = std::sqrt(2 * area[size_t(w)] / (2 * kPi / wedges));
    theta[size_t(w)] = -kPi + (w + 0.5) * 2 * kPi / wedges;
    s.radius_px.push_back(radius[size_t(w)]);
    s.mean_radius_px += radius[size_t(w)] / wedges;
    s.area_px2 += area[size_t(w)];
  }
  double best = 0, second = 0;
  std::complex<double> best_c;
  for (int m = 3; m <= 12; ++m) {
    std::complex<double> c = 0;
    for (int w = 0; w < wedges; ++w) c += radius[size_t(w)] * std::exp(std::complex<double>(0, -m * theta[size_t(w)]));
    const double a = std::abs(c);
    if (a > best) {
      second = best;
      best = a, s.vertices = m, best_c = c;
    } else {
      second = std::max(second, a);
    }
  }
  s.harmonic_ratio = best / second;
  const double period = 2 * kPi / s.vertices;
  s.corner_rad = std::fmod(std::fmod(-std::arg(best_c) / s.vertices, period) + period, period);
  return s;
}

// Difference of two angles mod 2 pi / n, in (-pi / n, pi / n].
double angle_difference(double a, double b, int n) {
  const double period = 2 * kPi / n;
  double d = std::fmod(a - b, period);
  if (d > 0.5 * period) d -= period;
  if (d <= -0.5 * period) d += period;
  return d;
}

// Raster position of a film point (the camera's mapping inverted: the lens inverts the image,
// film -x / -y is raster right / up; see film_point_mm).
Vec2d raster_of_film(const FilmGeometry& film, Vec2d f) {
  return {film.width_px * (0.5 - f.x / film.width_mm()), film.height_px * (0.5 + f.y / film.height_mm())};
}

// The prediction: light from points spread over the emitter's disk (radius kEmitterRadiusM,
// facing the lens, centred at `emitter_lens_mm`, lens frame) toward the front element,
// traced scene -> film, splatted where it meets the film (one count per ray into the
// pixel it lands in). For a distant source this is the point-spread function up to a factor.
Grey light_traced_spot(const LensSystem& lens, const FilmGeometry& film, Vec3d emitter_lens_mm, int rays, uint64_t seed,
                       Vec2d window_origin = {0, 0}, int window_w = 0, int window_h = 0) {
  if (window_w == 0) window_w = film.width_px, window_h = film.height_px;
  Grey g{window_w, window_h, std::vector<double>(size_t(window_w) * size_t(window_h), 0.0)};
  const LensSystem::Surface& front = lens.surfaces().front();
  // Aim at a disk twice the front rim's radius on the front vertex's plane: rays to the
  // curved cap's rim from off axis cross that plane beyond the rim's radius (the rest die
  // at the rim).
  Pcg32 rng(seed);
  for (int i = 0; i < rays; ++i) {
    const Vec2d e = concentric_sample_disk({rng.next_double(), rng.next_double()}) * (kEmitterRadiusM * 1000);
    const Vec2d q = concentric_sample_disk({rng.next_double(), rng.next_double()}) * (2 * front.aperture_radius_mm);
    const Vec3d o{emitter_lens_mm.x + e.x, emitter_lens_mm.y + e.y, emitter_lens_mm.z};
    LensRay out;
    if (!lens.trace_from_scene({o, normalize(Vec3d{q.x, q.y, front.vertex_z_mm} - o)}, &out).passed()) continue;
    const double t = -out.origin.z / out.direction.z;
    const Vec2d r = raster_of_film(film, {out.origin.x + t * out.direction.x, out.origin.y + t * out.direction.y});
    const int x = int(std::floor(r.x - window_origin.x)), y = int(std::floor(r.y - window_origin.y));
    if (x >= 0 && y >= 0 && x < window_w && y < window_h) g.at(x, y) += 1;
  }
  return g;
}

// A small emissive sphere (radiance 1) on a black background.
Scene emitter_scene(Vec3f centre_m) {
  Scene s;
  Material m = test::lambertian({0, 0, 0});
  m.emissive = {1, 1, 1};
  test::add_sphere(s, centre_m, float(kEmitterRadiusM), test::add_material(s, m), 16, 32);
  return s;
}

// The centre of the film at 96 x 96 px over a 4.6 mm diagonal: the spot is ~64 px across.
const FilmGeometry kCentreFilm{96, 96, 4.6};

ImageRgb render_centre_spot(const std::shared_ptr<LensSystem>& lens, int spp, uint64_t seed) {
  const Scene scene = emitter_scene({0, 0, float(-kEmitterDistanceM)});
  const Accel accel(scene);
  const RealisticCamera camera = make_realistic_camera(Mat4::identity(), lens, kCentreFilm, LensSampling::ExitPupil);
  RenderSettings rs;
  rs.width = kCentreFilm.width_px, rs.height = kCentreFilm.height_px;
  rs.spp = spp, rs.max_depth = 1, rs.seed = seed, rs.quiet = true, rs.threads = 2;
  return render_image(accel, camera, rs).image;
}

TEST(Bokeh, DefocusedPointRendersAsTheIrisPolygonThatTracingPredicts) {
  // Background bokeh (the emitter at 20 m, focus at 0.5 m): the light crosses over before
  // the film, so the film spot is the exit pupil (an upright image of the stop for the
  // double Gauss) turned by 180 degrees, and the image inverts the film again: the spot in
  // the picture has the iris's orientation as seen from the film, a corner at 90 deg +
  // rotation. Tolerances: 2 degrees for the corner angle (the spot is ~35 px in radius:
  // one pixel at the corner is 1.6 deg), 2% for the radius.
  struct Case {
    int blades;
    double rotation_deg, curvature;
  };
  for (const Case c : {Case{6, 15, 0}, Case{5, 0, 0}, Case{7, -10, 0.25}}) {
    SCOPED_TRACE(std::to_string(c.blades) + " blades at " + std::to_string(c.rotation_deg) + " deg");
    const auto lens = bokeh_lens({.blades = c.blades, .rotation_deg = c.rotation_deg, .curvature = c.curvature}, 2.8);
    ASSERT_TRUE(lens->iris()->has_blades());
    const Spot rendered = measure_spot(grey_of(render_centre_spot(lens, 256, 1)));
    const Spot traced = measure_spot(light_traced_spot(*lens, kCentreFilm, {0, 0, kEmitterDistanceM * 1000}, 1500000, 2));
    EXPECT_EQ(rendered.vertices, c.blades);
    EXPECT_EQ(traced.vertices, c.blades);
    EXPECT_GT(rendered.harmonic_ratio, 2.0);
    const double deg = 180 / kPi;
    EXPECT_NEAR(angle_difference(rendered.corner_rad, traced.corner_rad, c.blades) * deg, 0.0, 2.0);
    EXPECT_NEAR(angle_difference(rendered.corner_rad, (90 + c.rotation_deg) / deg, c.blades) * deg, 0.0, 2.0);
    EXPECT_NEAR(rendered.mean_radius_px / traced.mean_radius_px, 1.0, 0.02);
    EXPECT_GT(rendered.mean_radius_px, 25.0);  // the spot is resolved
    EXPECT_NEAR(rendered.cx, 48.0, 1.0);
    EXPECT_NEAR(rendered.cy, 48.0, 1.0);
  }
}

// --- the field edge: cat's eye ---

// A window of the full-frame film around film point `centre_mm`, rendered by the camera
// alone: each pixel the mean over `spp` samples of the camera weight times 1 where the ray
// hits the emitter sphere (radiance 1, black elsewhere), as render_image does with
// max_depth 1 but only for the window's pixels.
struct Window {
  FilmGeometry film{960, 640, 43.27};
  Vec2d origin;  // raster position of the window's top-left corner
  int size = 80;
};

Grey render_window(const RealisticCamera& camera, const Window& w, Vec3d emitter_world_m, int spp, uint64_t seed) {
  Grey g{w.size, w.size, std::vector<double>(size_t(w.size) * size_t(w.size), 0.0)};
  Pcg32 rng(seed);
  std::vector<CameraSample> samples(size_t(w.size) * size_t(spp));
  std::vector<std::optional<CameraRay>> rays(samples.size());
  for (int y = 0; y < w.size; ++y) {
    for (int x = 0; x < w.size; ++x)
      for (int k = 0; k < spp; ++k)
        samples[size_t(x * spp + k)] = {{w.origin.x + x + rng.next_double(), w.origin.y + y + rng.next_double()},
                                        {rng.next_double(), rng.next_double()}};
    generate_rays_batch(camera, samples, rays);
    for (int x = 0; x < w.size; ++x)
      for (int k = 0; k < spp; ++k) {
        const auto& r = rays[size_t(x * spp + k)];
        if (!r) continue;
        const Vec3d o = vec_cast<double>(r->origin), d = vec_cast<double>(r->direction);
        const Vec3d oc = o - emitter_world_m;
        const double b = dot(oc, d), c = dot(oc, oc) - kEmitterRadiusM * kEmitterRadiusM;
        if (b < 0 && b * b - c >= 0) g.at(x, y) += r->weight / spp;
      }
  }
  return g;
}

TEST(Bokeh, CatsEyeAtTheFieldEdgeIsThePolygonClippedByTheBarrel) {
  // The emitter where its chief ray lands at 85% of the half-diagonal, 30 degrees off the
  // x axis. (1) Exit-pupil and rear-element sampling render the same spot: block means of
  // 8 x 8 pixels within 4.5 standard errors (both estimated from two independent renders).
  // (2) The spot is what tracing light through the lens gives (its outline by angle). (3) It is clipped: its area is below 85% of the unclipped spot at the centre,
  // and it keeps corners of the hexagon (6-fold harmonic still the strongest).
  const auto lens = bokeh_lens({.blades = 6, .rotation_deg = 0}, 2.8);
  const Window w;
  const double h = 0.85 * 0.5 * w.film.diagonal_mm, phi = kPi / 6;
  const auto chief_x = find_chief_ray_rear_x_mm(*lens, h);
  ASSERT_TRUE(chief_x.has_value());
  LensRay chief_out;
  const Vec3d o{h, 0, 0};
  ASSERT_TRUE(lens->trace_from_film({o, normalize(Vec3d{*chief_x, 0, lens->rear_z_mm()} - o)}, &chief_out).passed());
  const double t = (kEmitterDistanceM * 1000 - chief_out.origin.z) / chief_out.direction.z;
  const Vec3d e{chief_out.origin.x + t * chief_out.direction.x, chief_out.origin.y + t * chief_out.direction.y,
                kEmitterDistanceM * 1000};
  const Vec3d emitter_lens{e.x * std::cos(phi) - e.y * std::sin(phi), e.x * std::sin(phi) + e.y * std::cos(phi), e.z};
  const Vec3d emitter_world{emitter_lens.x / 1000, emitter_lens.y / 1000, -emitter_lens.z / 1000};
  Window win = w;
  const Vec2d centre = raster_of_film(w.film, {h * std::cos(phi), h * std::sin(phi)});
  win.origin = {std::floor(centre.x) - win.size / 2, std::floor(centre.y) - win.size / 2};

  const RealisticCamera pupil = make_realistic_camera(Mat4::identity(), lens, w.film, LensSampling::ExitPupil);
  const RealisticCamera rear = make_realistic_camera(Mat4::identity(), lens, w.film, LensSampling::RearElement);
  const Grey p1 = render_window(pupil, win, emitter_world, 48, 11), p2 = render_window(pupil, win, emitter_world, 48, 12);
  const Grey r1 = render_window(rear, win, emitter_world, 192, 13), r2 = render_window(rear, win, emitter_world, 192, 14);
  int compared = 0;
  for (int by = 0; by < win.size / 8; ++by)
    for (int bx = 0; bx < win.size / 8; ++bx) {
      double sp = 0, dp = 0, sr = 0, dr = 0;
      for (int y = by * 8; y < by * 8 + 8; ++y)
        for (int x = bx * 8; x < bx * 8 + 8; ++x) {
          sp += p1.at(x, y) + p2.at(x, y), dp += std::pow(p1.at(x, y) - p2.at(x, y), 2);
          sr += r1.at(x, y) + r2.at(x, y), dr += std::pow(r1.at(x, y) - r2.at(x, y), 2);
        }
      const double n = 64, mp = sp / (2 * n), mr = sr / (2 * n);
      const double se = std::hypot(std::sqrt(dp) / (2 * n), std::sqrt(dr) / (2 * n));
      compared += mp > 0 || mr > 0;
      EXPECT_LE(std::abs(mp - mr), 4.5 * se + 1e-12) << "block " << bx << ", " << by << ": pupil " << mp << " rear " << mr;
    }
  EXPECT_GT(compared, 20);

  Grey rendered{win.size, win.size, std::vector<double>(p1.v.size())};
  for (size_t i = 0; i < p1.v.size(); ++i) rendered.v[i] = 0.5 * (p1.v[i] + p2.v[i]);
  const Grey traced = light_traced_spot(*lens, w.film, emitter_lens, 3000000, 5, win.origin, win.size, win.size);
  // Block by block, the render equals the traced spot scaled to the same total (4.5 sigma:
  // the render's error from its two halves, at least the Poisson error of its hits where
  // there are few (one hit adds about the smallest pixel value), the trace's Poisson error,
  // plus 3% of the block for the emitter's shape, a sphere here and a flat disk in the trace).
  double total_rendered = 0, total_traced = 0, one_hit = 1e300;
  for (size_t i = 0; i < rendered.v.size(); ++i) {
    total_rendered += rendered.v[i], total_traced += traced.v[i];
    if (p1.v[i] > 0) one_hit = std::min(one_hit, 0.5 * p1.v[i]);
  }
  const double scale = total_rendered / total_traced;
  for (int by = 0; by < win.size / 8; ++by)
    for (int bx = 0; bx < win.size / 8; ++bx) {
      double sr = 0, dr = 0, st = 0;
      for (int y = by * 8; y < by * 8 + 8; ++y)
        for (int x = bx * 8; x < bx * 8 + 8; ++x) {
          sr += rendered.at(x, y), dr += std::pow(p1.at(x, y) - p2.at(x, y), 2), st += traced.at(x, y);
        }
      const double se_render = std::max(0.5 * std::sqrt(dr), std::sqrt(scale * st * one_hit));
      const double se = std::hypot(se_render, scale * std::sqrt(st));
      EXPECT_LE(std::abs(sr - scale * st), 4.5 * se + 0.03 * sr + 1e-12)
          << "block " << bx << ", " << by << ": render " << sr << ", traced " << scale * st;
    }
  const Spot edge = measure_spot(rendered), traced_edge = measure_spot(traced);
  EXPECT_NEAR(edge.cx, traced_edge.cx, 1.0);
  EXPECT_NEAR(edge.cy, traced_edge.cy, 1.0);
  // The centre spot on the same film (0.036 mm pixels, as in the window).
  const Grey centre_traced = light_traced_spot(*lens, w.film, {0, 0, kEmitterDistanceM * 1000}, 1000000, 6,
                                               {w.film.width_px / 2.0 - win.size / 2, w.film.height_px / 2.0 - win.size / 2},
                                               win.size, win.size);
  const Spot centre_spot = measure_spot(centre_traced);
  EXPECT_LT(edge.area_px2, 0.85 * centre_spot.area_px2);
  EXPECT_GT(edge.area_px2, 0.2 * centre_spot.area_px2);
  EXPECT_EQ(centre_spot.vertices, 6);
}

// --- exposure ---

TEST(Bokeh, CentreIrradianceFollowsTheIrisArea) {
  // At the film centre with a small stop (f/8: the irradiance is the stop's area times a
  // factor that varies by < 0.1% across it), exit-pupil sampling, 200k samples per estimate
  // (standard error ~0.15%): (a) an iris of equivalent diameter D is as bright as the
  // circle of diameter D; (b) against the circle through its corners (diameter 2R) it is
  // darker by the analytic area ratio, N sin(2 pi / N) / (2 pi) for straight blades, plus
  // the circular segments rho^2 (theta - sin theta) / 2 of curved ones. Tolerance 4 sigma
  // + 0.3%.
  const FilmGeometry film{64, 64, 43.27};
  auto centre_irradiance = [&](const std::shared_ptr<LensSystem>& lens, uint64_t seed) {
    const RealisticCamera camera = make_realistic_camera(Mat4::identity(), lens, film, LensSampling::ExitPupil);
    return test::mean_camera_weight(camera, {0, 0}, 200000, seed);
  };
  for (const IrisShape shape : {IrisShape{.blades = 6}, IrisShape{.blades = 5, .rotation_deg = 12, .curvature = 0.5}}) {
    SCOPED_TRACE(std::to_string(shape.blades) + " blades, curvature " + std::to_string(shape.curvature));
    const auto iris_lens = bokeh_lens(shape, 8.0);
    const double d = iris_lens->stop_diameter_mm();
    const double r = iris_lens->iris()->circumradius_mm();
    const int n = shape.blades;
    double area = 0.5 * n * r * r * std::sin(2 * kPi / n);
    if (shape.curvature > 0) {
      const double rho = r / shape.curvature, theta = 2 * std::asin(r * std::sin(kPi / n) / rho);
      area += n * 0.5 * rho * rho * (theta - std::sin(theta));
    }
    const auto circle = bokeh_lens({}, 8.0);
    const auto corner_circle = bokeh_lens({}, 8.0);
    corner_circle->set_stop_diameter_mm(2 * r);
    const test::Estimate e_iris = centre_irradiance(iris_lens, 1);
    const test::Estimate e_circle = centre_irradiance(circle, 2);
    const test::Estimate e_corner = centre_irradiance(corner_circle, 3);
    EXPECT_NEAR(area, 0.25 * kPi * d * d, 1e-9 * area);
    const double ratio = e_iris.mean / e_circle.mean;
    const double ratio_se = ratio * std::hypot(e_iris.std_error / e_iris.mean, e_circle.std_error / e_circle.mean);
    EXPECT_NEAR(ratio, 1.0, 4 * ratio_se + 0.003);
    const double expected = area / (kPi * r * r);
    const double corner_ratio = e_iris.mean / e_corner.mean;
    const double corner_se =
        corner_ratio * std::hypot(e_iris.std_error / e_iris.mean, e_corner.std_error / e_corner.mean);
    EXPECT_NEAR(corner_ratio, expected, 4 * corner_se + 0.003) << "analytic " << expected;
    EXPECT_LT(expected, 0.99);
  }
}

TEST(Bokeh, ConstantHalfMaskHalvesTheImage) {
  const auto half = std::make_shared<const TransmissionMask>(4, 4, std::vector<float>(16, 0.5f), "half");
  const ImageRgb plain = render_centre_spot(bokeh_lens({.blades = 6}, 2.8), 16, 7);
  const ImageRgb masked = render_centre_spot(bokeh_lens({.blades = 6}, 2.8, half), 16, 7);
  double sum_plain = 0, sum_masked = 0;
  for (size_t i = 0; i < plain.pixels.size(); ++i) sum_plain += plain.pixels[i].x, sum_masked += masked.pixels[i].x;
  ASSERT_GT(sum_plain, 0);
  // Same samples, every weight times 0.5 (exact in binary floating point): the sums agree
  // to the film's rounding.
  EXPECT_NEAR(sum_masked / sum_plain, 0.5, 1e-6);
}

}  // namespace
}  // namespace lr
