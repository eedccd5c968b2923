// The spectral camera in whole renders (issue 9):
//  - with a lens that does not disperse it gives the RGB camera's image within noise (per
//    block z-test), and a white environment renders white (the film weights' normalisation);
//  - `--dispersion off` (LensSystem::at_wavelength at the d line) renders bit for bit what
//    the same lens renders without Abbe numbers;
//  - axial colour: the film distance of best focus per channel, measured on rendered images
//    of a point-like target, is the channel's sensitivity-weighted mean of the paraxial focus
//    at each wavelength;
//  - lateral colour: an off-axis point's R and B image centroids against the real chief rays
//    at the channels' mean wavelengths.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <optional>
#include <vector>

#include "camera/camera_factory.h"
#include "core/spectrum.h"
#include "lens_files/lens_file.h"
#include "lens_files/table_file.h"
#include "lens_tools/chromatic.h"
#include "optics/glass.h"
#include "optics/lens_analysis.h"
#include "optics/lens_system.h"
#include "pupils/exit_pupil.h"
#include "render/renderer.h"
#include "scene/accel.h"
#include "test_scenes.h"

namespace lr {
namespace {

using test::add_material;
using test::add_quad;
using test::add_sphere;
using test::lambertian;

RenderSettings settings(int width, int height, int spp, int max_depth, uint64_t seed = 0) {
  RenderSettings rs;
  rs.width = width;
  rs.height = height;
  rs.spp = spp;
  rs.max_depth = max_depth;
  rs.seed = seed;
  rs.quiet = true;
  rs.threads = 2;
  return rs;
}

FilmGeometry film(int width, int height, double diagonal_mm) {
  FilmGeometry f;
  f.width_px = width;
  f.height_px = height;
  f.diagonal_mm = diagonal_mm;
  return f;
}

// A textured-looking test scene: coloured spheres on a floor under a uniform sky.
Scene coloured_scene() {
  Scene s;
  s.environment.constant = {1.0f, 0.9f, 0.8f};
  add_quad(s, {-3, -0.5f, 2}, {6, 0, 0}, {0, 0, -8}, add_material(s, lambertian({0.7f, 0.7f, 0.7f})));
  add_sphere(s, {-0.6f, 0, -2}, 0.5f, add_material(s, lambertian({0.9f, 0.2f, 0.1f})));
  add_sphere(s, {0.6f, 0, -3}, 0.5f, add_material(s, lambertian({0.1f, 0.3f, 0.9f})));
  return s;
}

const Mat4 kLookDownZ = Mat4::look_at({0, 0.2, 1.5}, {0, 0, -2.5}, {0, 1, 0});

TEST(SpectralRender, NonDispersiveLensMatchesTheRgbCameraWithinNoise) {
  auto lens = std::make_shared<LensSystem>(load_lens_file("lenses/dgauss.dat"), 36.36);
  ASSERT_FALSE(lens->is_dispersive());
  const Scene scene = coloured_scene();
  const Accel accel(scene);
  const FilmGeometry f = film(48, 32, 43.27);
  RealisticCamera rgb = make_realistic_camera(kLookDownZ, lens, f, LensSampling::ExitPupil);
  RealisticCamera spectral = rgb;
  spectral.spectral = true;
  // Several independent renders of each: per 8x8 block and channel, the difference of the
  // means is tested against its standard error from the renders' spread (z-test, |z| < 4.5:
  // about 1e-5 per test if correct, 72 tests).
  constexpr int kRuns = 8, kBlock = 8, kBx = 6, kBy = 4;
  std::vector<double> sum_d(kBx * kBy * 3), sum_d2(kBx * kBy * 3);
  for (int run = 0; run < kRuns; ++run) {
    const RenderSettings rs = settings(48, 32, 8, 3, 100 + run);
    const ImageRgb a = render_image(accel, rgb, rs).image;
    const ImageRgb b = render_image(accel, spectral, settings(48, 32, 8, 3, 200 + run)).image;
    std::vector<double> d(kBx * kBy * 3);
    for (int y = 0; y < 32; ++y)
      for (int x = 0; x < 48; ++x)
        for (int c = 0; c < 3; ++c)
          d[size_t(((y / kBlock) * kBx + x / kBlock) * 3 + c)] += (b.at(x, y)[c] - a.at(x, y)[c]) / (kBlock * kBlock);
    for (size_t i = 0; i < d.size(); ++i) sum_d[i] += d[i], sum_d2[i] += d[i] * d[i];
  }
  for (size_t i = 0; i < sum_d.size(); ++i) {
    const double mean = sum_d[i] / kRuns;
    const double se = std::sqrt(std::max(0.0, sum_d2[i] / kRuns - mean * mean) / (kRuns - 1));
    EXPECT_LE(std::abs(mean), 4.5 * se + 1e-6) << "block " << i / 3 << " channel " << i % 3;
  }
}

TEST(SpectralRender, WhiteEnvironmentThroughANonDispersiveLensRendersWhite) {
  // Every camera sample that leaves the lens sees radiance (1, 1, 1): the spectral film adds
  // L w(λ) / p(λ), whose mean is 1 per channel, so each channel's image is the RGB image.
  auto lens = std::make_shared<LensSystem>(load_lens_file("lenses/dgauss.dat"), 36.36);
  Scene scene;
  scene.environment.constant = {1, 1, 1};
  const Accel accel(scene);
  const FilmGeometry f = film(8, 8, 0.5);  // near the axis: the irradiance is flat
  RealisticCamera spectral = make_realistic_camera(Mat4::identity(), lens, f, LensSampling::ExitPupil);
  spectral.spectral = true;
  RealisticCamera rgb = spectral;
  rgb.spectral = false;
  const RenderResult white = render_image(accel, spectral, settings(8, 8, 4096, 1));
  const RenderResult ref = render_image(accel, rgb, settings(8, 8, 4096, 1));
  double sum[3] = {}, sum_ref = 0;
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 8; ++x) {
      for (int c = 0; c < 3; ++c) sum[c] += white.image.at(x, y)[c] / 64;
      sum_ref += ref.image.at(x, y).y / 64;
    }
  // The weights |w/p| are at most about 3.5 and stratified in λ (the sampler's own
  // dimension): 262144 samples leave well under 0.5% noise per channel.
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(sum[c] / sum_ref, 1.0, 0.005) << "channel " << c;
}

TEST(SpectralRender, DispersionOffRendersBitForBitAsTheLensWithoutAbbeNumbers) {
  const LensPrescription with_vd = load_lens_file("lenses/patents/1953-angenieux-double-gauss-us2701982.dat");
  LensPrescription without_vd = with_vd;
  for (LensSurfaceSpec& s : without_vd.surfaces) s.abbe_number.reset();
  auto off = std::make_shared<LensSystem>(LensSystem(with_vd, 56.2).at_wavelength(kWavelengthD_nm));
  auto plain = std::make_shared<LensSystem>(without_vd, 56.2);
  const Scene scene = coloured_scene();
  const Accel accel(scene);
  const FilmGeometry f = film(40, 24, 43.27);
  for (LensSampling sampling : {LensSampling::ExitPupil, LensSampling::RearElement}) {
    const RealisticCamera a = make_realistic_camera(kLookDownZ, off, f, sampling);
    const RealisticCamera b = make_realistic_camera(kLookDownZ, plain, f, sampling);
    EXPECT_FALSE(a.spectral);
    const ImageRgb ia = render_image(accel, a, settings(40, 24, 4, 3)).image;
    const ImageRgb ib = render_image(accel, b, settings(40, 24, 4, 3)).image;
    EXPECT_EQ(std::memcmp(ia.pixels.data(), ib.pixels.data(), ia.pixels.size() * sizeof(Rgb)), 0);
  }
}

// --- axial and lateral colour of a catalogue-glass singlet ---

// Biconvex SCHOTT F2 singlet (R 50 / -50, 5 mm), stop 6 mm wide 2 mm behind it: f/8, so
// spherical aberration is small beside the colour.
std::shared_ptr<LensSystem> f2_singlet(double film_mm) {
  LensPrescription p = parse_lens_text("50 5 1.6 24\n-50 2 1 24\n0 0 0 6\n", "f2_singlet.dat");
  const GlassCatalogue catalogue = GlassCatalogue::load("lenses/glass/catalog.tsv");
  p.surfaces[0].glass = *catalogue.find("SCHOTT", "F2");
  p.surfaces[0].ior = catalogue_glass_index(*p.surfaces[0].glass, kWavelengthD_nm);
  return std::make_shared<LensSystem>(p, film_mm);
}

// Channel c of the spectral film is the w_c-weighted integral of the per-wavelength images
// (core/spectrum.h); with a defocus blur whose second moment is a (z - z0(λ))^2 + b, the
// channel's second moment is a parabola in z with its vertex at sum_λ w_c(λ) z0(λ).
// `real`: the per-wavelength focus is the smallest RMS spot of real rays (spherical
// aberration included) instead of the paraxial focus.
double predicted_channel_focus_mm(const LensSystem& lens, int channel, double focus_m, bool real = false) {
  const SpectralSampler& s = SpectralSampler::srgb();
  double z = 0;
  for (int i = 0; i < kSpectrumBins; ++i) {
    const double nm = kSpectrumMin_nm + i + 0.5;
    z += s.sensitivity(nm)[channel] *
         (real ? best_focus_film_distance_at(lens, nm, focus_m) : paraxial_film_distance_at(lens, nm, focus_m));
  }
  return z;
}

// Second moment about the centroid of each channel of an image (film mm^2), and the centroids.
struct Moments {
  double cx[3], cy[3], m2[3];
};
Moments image_moments(const ImageRgb& image, double pixel_mm) {
  Moments m{};
  for (int c = 0; c < 3; ++c) {
    double s = 0, sx = 0, sy = 0, sxx = 0;
    for (int y = 0; y < image.height; ++y)
      for (int x = 0; x < image.width; ++x) {
        const double v = image.at(x, y)[c], px = (x + 0.5) * pixel_mm, py = (y + 0.5) * pixel_mm;
        s += v, sx += v * px, sy += v * py, sxx += v * (px * px + py * py);
      }
    m.cx[c] = sx / s, m.cy[c] = sy / s;
    m.m2[c] = sxx / s - m.cx[c] * m.cx[c] - m.cy[c] * m.cy[c];
  }
  return m;
}

struct AxialMeasurement {
  double best[3], paraxial[3], real[3];  // film distance of best focus per channel, mm
};

// A small bright sphere (radius sphere_m) on the axis focus_m away, black elsewhere. A film
// sweep of nine renders, step_mm apart, starting start_mm from the d-line paraxial focus;
// per channel a parabola fitted to the blur's second moment gives the best focus, against
// the channel's sensitivity-weighted mean of the paraxial and real-ray focus per wavelength.
AxialMeasurement measure_axial_colour(const std::shared_ptr<LensSystem>& lens, double focus_m, double sphere_m,
                                      double start_mm, double step_mm, double diag_mm, int spp) {
  const double d_focus = paraxial_film_distance_at(*lens, kWavelengthD_nm, focus_m);
  Scene scene;
  add_sphere(scene, {0, 0, -float(focus_m)}, float(sphere_m), [&] {
    Material m = lambertian({0, 0, 0});
    m.emissive = {1, 1, 1};
    return add_material(scene, m);
  }());
  const Accel accel(scene);
  constexpr int kPx = 96;
  const double pixel_mm = diag_mm / std::sqrt(2.0) / kPx;
  constexpr int kSteps = 9;
  std::vector<double> zs, m2[3];
  for (int k = 0; k < kSteps; ++k) {
    const double z = d_focus + start_mm + k * step_mm;
    auto at = std::make_shared<LensSystem>(*lens);
    at->set_film_distance_mm(z);
    const RealisticCamera camera = make_realistic_camera(Mat4::identity(), at, film(kPx, kPx, diag_mm), LensSampling::ExitPupil);
    EXPECT_TRUE(camera.spectral);
    const Moments m = image_moments(render_image(accel, camera, settings(kPx, kPx, spp, 1, uint64_t(k))).image, pixel_mm);
    zs.push_back(z - d_focus);
    for (int c = 0; c < 3; ++c) m2[c].push_back(m.m2[c]);
  }
  AxialMeasurement r{};
  for (int c = 0; c < 3; ++c) {
    // Least-squares parabola m2 = a z^2 + b z + c0 (normal equations, z in mm around the d focus).
    double s[5] = {}, t[3] = {};
    for (size_t i = 0; i < zs.size(); ++i) {
      double p = 1;
      for (int e = 0; e < 5; ++e, p *= zs[i]) s[e] += p;
      t[0] += m2[c][i], t[1] += m2[c][i] * zs[i], t[2] += m2[c][i] * zs[i] * zs[i];
    }
    // Solve [[s4 s3 s2][s3 s2 s1][s2 s1 s0]] (a b c0) = (t2 t1 t0) by Cramer's rule.
    auto det3 = [](double a, double b, double c, double d, double e, double f, double g, double h, double i) {
      return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g);
    };
    const double det = det3(s[4], s[3], s[2], s[3], s[2], s[1], s[2], s[1], s[0]);
    const double a = det3(t[2], s[3], s[2], t[1], s[2], s[1], t[0], s[1], s[0]) / det;
    const double b = det3(s[4], t[2], s[2], s[3], t[1], s[1], s[2], t[0], s[0]) / det;
    EXPECT_GT(a, 0) << "channel " << c;
    r.best[c] = d_focus - b / (2 * a);
    r.paraxial[c] = predicted_channel_focus_mm(*lens, c, focus_m);
    r.real[c] = predicted_channel_focus_mm(*lens, c, focus_m, true);
  }
  std::printf("best focus R %.4f G %.4f B %.4f mm; predicted paraxial %.4f %.4f %.4f, real rays %.4f %.4f %.4f mm\n",
              r.best[0], r.best[1], r.best[2], r.paraxial[0], r.paraxial[1], r.paraxial[2], r.real[0], r.real[1],
              r.real[2]);
  return r;
}

TEST(SpectralRender, AxialColourBestFocusPerChannelFollowsThePerWavelengthParaxialFocus) {
  // F2 (Vd 36) at f = 41 mm, f/8: the blue channel focuses ~1.3 mm in front of the d line,
  // the red one ~0.1 mm behind. The sweep covers both, and the film window holds the widest
  // blur. The sphere (5 mm radius: its image, 0.04 mm, only adds a constant to the blur's
  // second moment) is 5 m away.
  const AxialMeasurement m = measure_axial_colour(f2_singlet(40), 5.0, 0.005, -1.8, 0.3, 0.9, 24);
  // F2 at f ~ 41 mm: the red channel focuses ~1.2 mm behind the blue one.
  const double spread = m.paraxial[0] - m.paraxial[2];
  EXPECT_GT(spread, 0.8);
  // Between channels: the paraxial colour. Each channel's own focus: spherical aberration at
  // f/8 moves it ~0.2 mm toward the lens, which the real-ray focus per wavelength includes.
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(m.best[c] - m.best[1], m.paraxial[c] - m.paraxial[1], 0.05 * spread) << "channel " << c;
    EXPECT_NEAR(m.best[c], m.real[c], 0.03 * spread) << "channel " << c;
  }
}

TEST(SpectralRender, AxialColourOfAPatentLens) {
  // The 1971 Nikon retrofocus (EFL 100 mm, nd/Vd model glasses) at f/8, a point 5 m away
  // (2 mm radius: a 0.04 mm image): per channel the best focus of the render against the
  // real-ray focus per wavelength (the R - B colour is about 1 mm).
  auto lens = std::make_shared<LensSystem>(load_lens_file("lenses/patents/1971-nikon-retrofocus-wideangle-us3583791.dat"), 130);
  lens->set_stop_diameter_mm(stop_diameter_for_f_number(*lens, 8));
  const AxialMeasurement m = measure_axial_colour(lens, 5.0, 0.002, -1.4, 0.25, 0.6, 8);
  const double spread = m.real[0] - m.real[2];
  EXPECT_GT(spread, 0.3);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(m.best[c] - m.best[1], m.real[c] - m.real[1], 0.1 * spread) << "channel " << c;
}

// Film height of the real chief ray (through the stop centre) that comes from the object
// point at height object_mm, object_z_mm from the film, for a lens at one wavelength; by
// bisection on the film height (the image is inverted: object +x comes to film -x).
double chief_ray_height_for_object(const LensSystem& lens, double object_mm, double object_z_mm) {
  // nullopt where no chief ray gets through: beyond the field, so the bisection steps back.
  auto object_x = [&](double h) -> std::optional<double> {
    const auto x = find_chief_ray_rear_x_mm(lens, h);
    if (!x) return std::nullopt;
    const Vec3d o{h, 0, 0};
    LensRay out;
    if (!lens.trace_from_film({o, normalize(Vec3d{*x, 0, lens.rear_z_mm()} - o)}, &out).passed()) return std::nullopt;
    return out.origin.x + (object_z_mm - out.origin.z) * out.direction.x / out.direction.z;
  };
  double lo = 0, hi = 30;
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    const auto x = object_x(mid);
    (x && *x > -object_mm ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

struct LateralMeasurement {
  double measured[3], predicted[3];
};
LateralMeasurement measure_lateral_colour(std::shared_ptr<LensSystem> lens, double object_mm, double focus_m,
                                          double sphere_m, double diag_mm, int px, int spp) {
  Scene scene;
  Material glow = lambertian({0, 0, 0});
  glow.emissive = {1, 1, 1};
  // On the film diagonal of the square film (its half-diagonal is diag / 2, its half-width diag / 2.83).
  const float off_axis = float(object_mm * 1e-3 / std::sqrt(2.0));
  add_sphere(scene, {off_axis, off_axis, -float(focus_m)}, float(sphere_m), add_material(scene, glow));
  const Accel accel(scene);
  const double pixel_mm = diag_mm / std::sqrt(2.0) / px;
  const RealisticCamera camera = make_realistic_camera(Mat4::identity(), lens, film(px, px, diag_mm), LensSampling::ExitPupil);
  EXPECT_TRUE(camera.spectral);
  const Moments m = image_moments(render_image(accel, camera, settings(px, px, spp, 1)).image, pixel_mm);
  const double centre = 0.5 * px * pixel_mm;
  LateralMeasurement r{};
  const SpectralSampler& s = SpectralSampler::srgb();
  for (int c = 0; c < 3; ++c) {
    r.measured[c] = std::hypot(m.cx[c] - centre, m.cy[c] - centre);
    r.predicted[c] = chief_ray_height_for_object(lens->at_wavelength(s.channel_mean_wavelength_nm(c)), object_mm, focus_m * 1000);
  }
  std::printf("centroid radius R %.4f G %.4f B %.4f mm; chief rays at the mean wavelengths %.4f %.4f %.4f mm\n",
              r.measured[0], r.measured[1], r.measured[2], r.predicted[0], r.predicted[1], r.predicted[2]);
  return r;
}

TEST(SpectralRender, LateralColourOfAnOffAxisPointFollowsTheChiefRaysAtTheChannelWavelengths) {
  // An F2 singlet with its stop 15 mm behind it (a stop away from the lens gives lateral
  // colour), a small bright sphere 5 m away and 0.6 m off the axis, film at the d-line
  // focus. The R and B image centroids' distances from the image centre against the real
  // chief rays at the channels' mean wavelengths.
  constexpr double kFocusM = 5.0;
  LensPrescription p = parse_lens_text("50 5 1.6 24\n-50 15 1 24\n0 0 0 2\n", "f2_singlet_far_stop.dat");
  const GlassCatalogue catalogue = GlassCatalogue::load("lenses/glass/catalog.tsv");
  p.surfaces[0].glass = *catalogue.find("SCHOTT", "F2");
  p.surfaces[0].ior = catalogue_glass_index(*p.surfaces[0].glass, kWavelengthD_nm);
  auto lens = std::make_shared<LensSystem>(p, 40);
  lens->set_film_distance_mm(paraxial_film_distance_at(*lens, kWavelengthD_nm, kFocusM));
  const LateralMeasurement m = measure_lateral_colour(lens, 600, kFocusM, 0.01, 12, 320, 16);
  const double spread = m.predicted[0] - m.predicted[2];
  EXPECT_GT(std::abs(spread), 0.1);  // three pixels
  EXPECT_NEAR(m.measured[0] - m.measured[2], spread, 0.15 * std::abs(spread));
  EXPECT_NEAR(m.measured[1], m.predicted[1], 0.05);
}

TEST(SpectralRender, LateralColourOfAPatentLens) {
  // The 1971 Nikon retrofocus (nd/Vd model glasses) at f/8, focused at 5 m, a point at 70%
  // of the full-frame half-diagonal: its R - B shift (about +40 um: blue
  // images closer to the axis) against the chief rays at the channels' mean wavelengths.
  constexpr double kFocusM = 5.0;
  auto lens = std::make_shared<LensSystem>(load_lens_file("lenses/patents/1971-nikon-retrofocus-wideangle-us3583791.dat"), 130);
  lens->set_film_distance_mm(film_distance_for_focus(*lens, kFocusM));
  lens->set_stop_diameter_mm(stop_diameter_for_f_number(*lens, 8));
  const double object_mm = 0.7 * 21.635 / 100.0 * kFocusM * 1000;  // about 70% of the field
  const LateralMeasurement m = measure_lateral_colour(lens, object_mm, kFocusM, 0.004, 43.27, 640, 8);
  const double spread = m.predicted[0] - m.predicted[2];
  EXPECT_GT(std::abs(spread), 0.01);
  EXPECT_NEAR(m.measured[0] - m.measured[2], spread, 0.25 * std::abs(spread) + 0.002);
}

}  // namespace
}  // namespace lr
