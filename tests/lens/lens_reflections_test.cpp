// Reflections inside the lens (issue 26): the reflect-or-refract choice against the
// closed-form multiple-reflection sums of a glass plate, energy per wavelength, both trace
// directions and the batch tracer against the scalar one; coatings against Fresnel and
// thin-film closed forms.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <map>
#include <vector>
#include <numbers>

#include "core/rng.h"
#include "core/sampling.h"
#include "lens_files/lens_file.h"
#include "optics/coating.h"
#include "optics/lens_system.h"

namespace lr {
namespace {

constexpr double kPi = std::numbers::pi;

LensSurfaceSpec surface(double radius, double thickness, double ior, double aperture, bool stop = false) {
  LensSurfaceSpec s;
  s.radius_mm = radius;
  s.thickness_mm = thickness;
  s.ior = ior;
  s.aperture_diameter_mm = aperture;
  s.is_stop = stop;
  return s;
}

// A stop in air, then a flat plate of index n, 5 mm thick, wide enough that no ray is lost
// at a rim.
LensSystem plate(double n, int reflections, double sensor_reflectance = 0) {
  LensPrescription p;
  p.name = "plate";
  p.surfaces = {surface(0, 2, 0, 1000, true), surface(0, 5, n, 1000), surface(0, 0, 1, 1000)};
  p.stop_index = 0;
  LensSystem lens(p, 10);
  lens.set_reflections({.max_reflections = reflections, .sensor_reflectance = sensor_reflectance, .default_coating = {}});
  return lens;
}

struct Tally {
  double passed = 0, left = 0, n = 0;
  double passed2 = 0;
  void add(const ReflectingTraceOutcome& o) {
    n += 1;
    if (o.trace.fate == RayFate::Passed) passed += o.trace.transmission, passed2 += o.trace.transmission * o.trace.transmission;
    if (o.trace.fate == RayFate::LeftBackward) left += o.trace.transmission;
  }
  // Standard error of the mean passed weight.
  double passed_error() const { return std::sqrt(std::max(0.0, passed2 / n - (passed / n) * (passed / n)) / n); }
};

TEST(LensReflections, PlateAtNormalIncidenceMatchesTheMultipleReflectionSums) {
  // Bare glass at normal incidence reflects R = ((n - 1) / (n + 1))^2 on each side. With at
  // most 2 reflections, the paths are (T = 1 - R): through, T^2; through after two internal
  // reflections, T^2 R^2; back out after one, R (front) and T R T (back face). The
  // estimator chooses with probability R, so the mean weights are these sums.
  const double n = 1.5, R = std::pow((n - 1) / (n + 1), 2), T = 1 - R;
  const LensSystem lens = plate(n, 2);
  Tally from_film, from_scene;
  const int rays = 400000;
  for (int k = 0; k < rays; ++k) {
    ReflectionStream s1{uint64_t(k)}, s2{uint64_t(k) + (1ull << 40)};
    LensRay out;
    from_film.add(lens.trace_from_film_reflecting({{0, 0, 0}, {0, 0, 1}}, s1, &out));
    from_scene.add(lens.trace_from_scene_reflecting({{0, 0, 100}, {0, 0, -1}}, s2, &out));
  }
  for (const Tally* t : {&from_film, &from_scene}) {
    const double sigma = std::sqrt(R / rays);  // a generous bound on either mean's error
    EXPECT_NEAR(t->passed / t->n, T * T * (1 + R * R), 5 * sigma);
    EXPECT_NEAR(t->left / t->n, R + T * T * R, 5 * sigma);
  }
}

TEST(LensReflections, PastTheLimitRaysRefractWithWeightT) {
  // One reflection allowed: a ray that reflected at the back face refracts out of the
  // front with weight T (and the one through without reflection carries T^2 by choice).
  const double n = 1.7, R = std::pow((n - 1) / (n + 1), 2), T = 1 - R;
  const LensSystem lens = plate(n, 1);
  Tally t;
  const int rays = 200000;
  for (int k = 0; k < rays; ++k) {
    ReflectionStream s{uint64_t(k) * 7919};
    LensRay out;
    t.add(lens.trace_from_film_reflecting({{0, 0, 0}, {0, 0, 1}}, s, &out));
  }
  EXPECT_NEAR(t.passed / t.n, T * T, 5 * t.passed_error());
  EXPECT_NEAR(t.left / t.n, R + T * R * T, 5 * std::sqrt(R / rays));
}

TEST(LensReflections, EnergyIsConservedPerWavelengthThroughTheDoubleGauss) {
  // Lossless glass and no reflection limit in practice (16): every ray leaves through the
  // front, back through the film side, or is stopped by a rim, the stop or the barrel. With
  // the rims taken away (huge clear apertures, no stop) nothing is absorbed: transmitted +
  // reflected + absorbed = incident at each wavelength, within the paths beyond 16
  // reflections.
  LensPrescription p = load_lens_file("lenses/dgauss.50mm.dat");
  for (LensSurfaceSpec& s : p.surfaces) s.aperture_diameter_mm = s.is_stop ? 1000 : s.aperture_diameter_mm;
  LensSystem lens(p, 36.1);
  lens.set_reflections({.max_reflections = 16, .sensor_reflectance = 0, .default_coating = {}});
  for (double wavelength : {450.0, 550.0, 650.0}) {
    SCOPED_TRACE(wavelength);
    double passed = 0, left = 0, absorbed = 0, rays = 0;
    for (int k = 0; k < 20000; ++k) {
      // Paraxial rays from the film near the axis: they meet every surface inside its rim.
      const Vec2d q = concentric_sample_disk({(k % 200 + 0.5) / 200, (k / 200 + 0.5) / 100}) * 2.0;
      ReflectionStream s{uint64_t(k)};
      LensRay out;
      const ReflectingTraceOutcome o =
          lens.trace_from_film_reflecting({{0, 0, 0}, normalize(Vec3d{q.x, q.y, lens.rear_z_mm()})}, s, &out, nullptr,
                                          wavelength);
      rays += 1;
      if (o.trace.fate == RayFate::Passed) passed += o.trace.transmission;
      else if (o.trace.fate == RayFate::LeftBackward) left += o.trace.transmission;
      else absorbed += 1;
    }
    // Reflected rays run wide and a few end on a rim (weight 1 each: no choice yet lost any).
    EXPECT_LT(absorbed / rays, 0.01);
    EXPECT_NEAR((passed + left + absorbed) / rays, 1.0, 1e-9);
    // Twelve surfaces of about 5% each: much light goes back.
    EXPECT_GT(left / rays, 0.2);
  }
}

TEST(LensReflections, SensorReflectionSendsLightBackThroughTheLens) {
  // Through a plate with the sensor reflecting R_s: light traced from the scene lands with
  // weight T^2 (1 - R_s) past the limit, or on the first landing reflects back. From the film
  // the sensor records 1 - R_s of what arrives: both directions give the same film value.
  const double n = 1.5, Rs = 0.2, R = std::pow((n - 1) / (n + 1), 2), T = 1 - R;
  const LensSystem lens = plate(n, 2, Rs);
  Tally film, scene;
  const int rays = 400000;
  for (int k = 0; k < rays; ++k) {
    ReflectionStream s1{uint64_t(k)}, s2{uint64_t(k) ^ 0xabcdef};
    LensRay out;
    film.add(lens.trace_from_film_reflecting({{0, 0, 0}, {0, 0, 1}}, s1, &out));
    scene.add(lens.trace_from_scene_reflecting({{0, 0, 100}, {0, 0, -1}}, s2, &out));
  }
  // Paths to the film with at most 2 reflections (the sensor bounce counts as one): straight,
  // T^2; two reflections in the plate, T^2 R^2; off the sensor and back off the plate's back
  // face, T^2 R_s R, or off its front face, T^2 R_s T R T; each landing with 1 - R_s.
  const double expected = T * T * (1 - Rs) * (1 + R * R + Rs * (R + T * T * R));
  EXPECT_NEAR(film.passed / film.n, expected, 5 * film.passed_error());
  EXPECT_NEAR(scene.passed / scene.n, expected, 5 * scene.passed_error());
}

TEST(LensReflections, BatchTracerDrawsTheScalarTracersChoices) {
  LensSystem lens(load_lens_file("lenses/dgauss.50mm.dat"), 36.1);
  lens.set_reflections({.max_reflections = 2, .sensor_reflectance = 0, .default_coating = single_layer_coating()});
  Pcg32 rng(7);
  int reflected = 0, compared = 0;
  for (int b = 0; b < 64; ++b) {
    LensRayBatch batch;
    batch.count = LensRayBatch::kCapacity;
    std::vector<LensRay> in;
    for (int j = 0; j < batch.count; ++j) {
      const Vec3d film{rng.next_double() * 10 - 5, rng.next_double() * 10 - 5, 0};
      const Vec2d q = concentric_sample_disk({rng.next_double(), rng.next_double()}) * 14.0;
      in.push_back({film, normalize(Vec3d{q.x - film.x, q.y - film.y, lens.rear_z_mm()})});
      batch.set(j, in.back());
      batch.reflection_key[j] = rng.next_u32();
    }
    const LensRayBatch keys = batch;
    lens.trace_from_film_batch(batch);
    for (int j = 0; j < batch.count; ++j) {
      ReflectionStream s{keys.reflection_key[j]};
      LensRay out;
      const ReflectingTraceOutcome o = lens.trace_from_film_reflecting(in[size_t(j)], s, &out);
      ASSERT_EQ(batch.fate[j], o.trace.fate) << b << " " << j;
      EXPECT_EQ(batch.reflections[j], o.reflections);
      reflected += o.reflections > 0;
      if (!o.passed()) continue;
      EXPECT_NEAR(batch.transmission[j], o.trace.transmission, 1e-12);
      EXPECT_NEAR(length(batch.ray(j).origin - out.origin), 0, 1e-9);
      EXPECT_NEAR(length(batch.ray(j).direction - out.direction), 0, 1e-9);
      ++compared;
    }
  }
  EXPECT_GT(compared, 500);
  EXPECT_GT(reflected, 50);  // rays that reflect, traced alone after the vector code
}

// Bidirectional weights need the probability of a ray's internal path (LensPath): the
// product of R and 1 - R over the choices that made it. Checked against the drawn tracer
// itself, by frequency: many rays with their own streams through the double Gauss (with a
// reflecting sensor, so that paths turn at the film too), each distinct path's count against
// N times the replayed probability (binomial, 4.5 sigma), in both trace directions; the
// paths' recorded probabilities are the replayed ones; and a path replayed from the other
// end, reversed, returns to the ray's start.
TEST(LensReflections, ReplayedPathProbabilitiesAreTheDrawnFrequencies) {
  LensSystem lens(load_lens_file("lenses/dgauss.dat"), 36.36);
  lens.set_reflections({.max_reflections = 2, .sensor_reflectance = 0.2, .default_coating = {}});
  const LensRay from_scene{{3.0, -2.0, lens.front_z_mm() + 40.0}, normalize(Vec3d{-0.08, 0.05, -1.0})};
  const LensRay from_film{{2.0, 1.5, 0.0}, normalize(Vec3d{0.03, -0.05, 1.0})};
  constexpr int kRays = 300000;
  for (const bool scene_side : {true, false}) {
    SCOPED_TRACE(scene_side ? "scene -> film" : "film -> scene");
    const LensRay in = scene_side ? from_scene : from_film;
    std::map<std::vector<int>, int> counts;
    std::map<std::vector<int>, double> recorded;
    for (int i = 0; i < kRays; ++i) {
      ReflectionStream stream{mix_bits(uint64_t(i) + 77)};
      LensRay out;
      LensPath path;
      const ReflectingTraceOutcome o = scene_side ? lens.trace_from_scene_reflecting(in, stream, &out, nullptr, kWavelengthD_nm, &path)
                                                  : lens.trace_from_film_reflecting(in, stream, &out, nullptr, kWavelengthD_nm, &path);
      if (!o.passed()) continue;
      const std::vector<int> key(path.reflected_at.begin(), path.reflected_at.begin() + path.count);
      ++counts[key];
      recorded[key] = path.choice_probability;
    }
    int checked = 0;
    for (const auto& [key, count] : counts) {
      LensPath path;
      path.count = int(key.size());
      std::copy(key.begin(), key.end(), path.reflected_at.begin());
      double p = 0;
      LensRay out;
      const ReflectingTraceOutcome o = scene_side ? lens.trace_from_scene_replaying(in, path, &out, kWavelengthD_nm, &p)
                                                  : lens.trace_from_film_replaying(in, path, &out, kWavelengthD_nm, &p);
      ASSERT_TRUE(o.passed());
      EXPECT_NEAR(recorded[key], p, 1e-12 * p);
      const double expected = kRays * p;
      EXPECT_LT(std::abs(count - expected), 4.5 * std::sqrt(expected * (1 - p)) + 1.0)
          << "path of " << key.size() << " reflections: " << count << " rays, expected " << expected;
      // Reversed from the far end, it comes back to the start.
      double p_back = 0;
      LensRay back;
      // From the film point where it lands, or from a point 50 mm out along the ray leaving the front.
      const double t_film = -out.origin.z / out.direction.z;
      const LensRay reversed{scene_side ? out.origin + out.direction * t_film : out.origin + out.direction * 50.0,
                             -out.direction};
      const ReflectingTraceOutcome b = scene_side ? lens.trace_from_film_replaying(reversed, path.reversed(), &back, kWavelengthD_nm, &p_back)
                                                  : lens.trace_from_scene_replaying(reversed, path.reversed(), &back, kWavelengthD_nm, &p_back);
      if (scene_side) {
        // Traced from the film it leaves the front: back along the incoming ray's line.
        ASSERT_TRUE(b.passed());
        const Vec3d to_start = in.origin - back.origin;
        EXPECT_NEAR(length(cross(to_start, in.direction)), 0.0, 1e-6);
        EXPECT_NEAR(dot(back.direction, in.direction), -1.0, 1e-9);
      } else {
        ASSERT_TRUE(b.passed());
        const double t = -back.origin.z / back.direction.z;  // to the film plane
        EXPECT_NEAR(back.origin.x + t * back.direction.x, in.origin.x, 1e-6);
        EXPECT_NEAR(back.origin.y + t * back.direction.y, in.origin.y, 1e-6);
      }
      EXPECT_GT(p_back, 0.0);
      if (count >= 20) ++checked;
    }
    // The sequential path and several ghosts (one and two reflections, at glass and film).
    EXPECT_GE(checked, 8);
  }
}

TEST(LensReflections, OffIsTheSequentialTrace) {
  // Reflections off (0) leave trace_from_film as it is; on, a ray that draws no reflection
  // follows the sequential path exactly.
  LensSystem lens(load_lens_file("lenses/dgauss.50mm.dat"), 36.1);
  const LensSystem off = lens;
  lens.set_reflections({.max_reflections = 2, .sensor_reflectance = 0, .default_coating = {}});
  for (int k = 0; k < 2000; ++k) {
    const Vec2d q = concentric_sample_disk({(k % 40 + 0.5) / 40, (k / 40 + 0.5) / 50}) * 12.0;
    const LensRay in{{1, 2, 0}, normalize(Vec3d{q.x - 1, q.y - 2, lens.rear_z_mm()})};
    LensRay a, b;
    ReflectionStream s{uint64_t(k)};
    const TraceOutcome seq = off.trace_from_film(in, &a);
    const ReflectingTraceOutcome refl = lens.trace_from_film_reflecting(in, s, &b);
    if (refl.reflections == 0 && refl.passed()) {
      ASSERT_TRUE(seq.passed());
      EXPECT_EQ(a.origin.x, b.origin.x);
      EXPECT_EQ(a.direction.z, b.direction.z);
    }
  }
}

// ---- Coatings ------------------------------------------------------------------------

double fresnel_by_hand(double n1, double n2, double theta1) {
  const double s1 = std::sin(theta1), c1 = std::cos(theta1);
  const double s2 = n1 * s1 / n2, c2 = std::sqrt(1 - s2 * s2);
  const double rs = (n1 * c1 - n2 * c2) / (n1 * c1 + n2 * c2);
  const double rp = (n2 * c1 - n1 * c2) / (n2 * c1 + n1 * c2);
  return 0.5 * (rs * rs + rp * rp);
}

TEST(Coating, BareInterfaceIsFresnel) {
  // Normal incidence: ((n1 - n2) / (n1 + n2))^2 = 0.04 for 1 -> 1.5.
  EXPECT_NEAR(surface_reflectance(Coating{}, 1.0, 1.5, 1.0, 1.0, 550, true), 0.04, 1e-15);
  // 60 degrees, 1 -> 1.5: cos_t = sqrt(2/3), r_s = -0.42020, r_p = -0.04245 (by hand).
  const double c1 = std::cos(kPi / 3), s2 = std::sin(kPi / 3) / 1.5, c2 = std::sqrt(1 - s2 * s2);
  EXPECT_NEAR(surface_reflectance(Coating{}, 1.0, 1.5, c1, c2, 550, true), 0.5 * (0.17657 + 0.00180), 1e-5);
  // Brewster's angle: R_p = 0, so R = R_s / 2.
  const double brewster = std::atan(1.5);
  const double cb = std::cos(brewster), sb2 = std::sin(brewster) / 1.5, cb2 = std::sqrt(1 - sb2 * sb2);
  const double rs = (cb - 1.5 * cb2) / (cb + 1.5 * cb2);
  EXPECT_NEAR(surface_reflectance(Coating{}, 1.0, 1.5, cb, cb2, 550, true), 0.5 * rs * rs, 1e-15);
  // The transfer-matrix method with no layers (or a layer of zero thickness) is the same.
  for (double theta : {0.0, 0.3, 1.0, 1.4}) {
    EXPECT_NEAR(stack_response({}, 1.0, 1.5, std::cos(theta), 550).reflectance, fresnel_by_hand(1.0, 1.5, theta), 1e-14);
    EXPECT_NEAR(stack_response({{2.0, 0.0}}, 1.5, 1.0, std::cos(theta * 0.4), 550).reflectance,
                fresnel_by_hand(1.5, 1.0, theta * 0.4), 1e-14);
  }
}

TEST(Coating, QuarterWaveLayerHasItsClosedFormMinimum) {
  // R = ((n0 ns - nc^2) / (n0 ns + nc^2))^2 at the design wavelength, normal incidence:
  // MgF2 on n = 1.52 gives 1.26%; a layer of index sqrt(1.52) gives 0.
  const double n0 = 1, ns = 1.52, nc = 1.38;
  const Coating mgf2 = single_layer_coating(550, nc);
  const double expected = std::pow((n0 * ns - nc * nc) / (n0 * ns + nc * nc), 2);
  EXPECT_NEAR(surface_reflectance(mgf2, n0, ns, 1, 1, 550, true), expected, 1e-14);
  EXPECT_NEAR(surface_reflectance(single_layer_coating(550, std::sqrt(ns)), n0, ns, 1, 1, 550, true), 0, 1e-14);
  // ... and it is the minimum over wavelength (the reflectance rises on both sides).
  EXPECT_GT(surface_reflectance(mgf2, n0, ns, 1, 1, 450, true), expected);
  EXPECT_GT(surface_reflectance(mgf2, n0, ns, 1, 1, 700, true), expected);
  // A half-wave layer is absent at its design wavelength: bare glass.
  const Coating half{.layers = {{2.0, 550 / (2 * 2.0)}}, .name = "half wave"};
  EXPECT_NEAR(surface_reflectance(half, n0, ns, 1, 1, 550, true), 0.5 * 2 * std::pow((ns - 1) / (ns + 1), 2), 1e-14);
}

TEST(Coating, QuarterHalfQuarterStackAtItsDesignWavelength) {
  // At 550 nm the half-wave ZrO2 layer is absent and the two quarter waves give the
  // admittance Y = n1^2 ns / n2^2 (Macleod §2.2: a quarter wave turns Y into n^2 / Y), so
  // R = ((1 - Y) / (1 + Y))^2: 1.38^2 1.52 / 1.62^2 = 1.103, R = 0.24%.
  const double ns = 1.52, Y = 1.38 * 1.38 * ns / (1.62 * 1.62);
  const Coating qhq = quarter_half_quarter_coating(550);
  EXPECT_NEAR(surface_reflectance(qhq, 1, ns, 1, 1, 550, true), std::pow((1 - Y) / (1 + Y), 2), 1e-14);
  // Broadband: below 1% over 450-650 nm, where a bare surface reflects 4.3% and the single
  // layer rises above 1.5% at the ends (Macleod fig. 4.9 shows the same shape).
  for (double l = 450; l <= 650; l += 10) EXPECT_LT(surface_reflectance(qhq, 1, ns, 1, 1, l, true), 0.01) << l;
}

// The published quarter-half-quarter design's whole reflectance curve (Lockhart and King
// 1947; Macleod §4.2.3), 400-700 nm at normal and 45 degree incidence, against an algorithm
// independent of the code's characteristic matrices: Rouard's recursion of Airy sums, which
// adds the layers one at a time from the substrate up, each interface by its Fresnel
// amplitude, r <- (r_j + r e^{-2 i delta_j}) / (1 + r_j r e^{-2 i delta_j}) (Heavens, Optical
// Properties of Thin Solid Films, §4.7), for s and p.
TEST(Coating, QuarterHalfQuarterCurveMatchesRouardsRecursion) {
  const double ns = 1.52;
  const Coating qhq = quarter_half_quarter_coating(550);
  ASSERT_EQ(qhq.layers.size(), 3u);
  for (const double angle_deg : {0.0, 45.0}) {
    const double sin0 = std::sin(angle_deg * kPi / 180);
    const double cos0 = std::cos(angle_deg * kPi / 180);
    // Media from the air (0) through the layers to the substrate; cosines by Snell.
    std::vector<double> n{1.0};
    for (const CoatingLayer& l : qhq.layers) n.push_back(l.index);
    n.push_back(ns);
    std::vector<double> cosines;
    for (double ni : n) cosines.push_back(std::sqrt(1 - sin0 * sin0 / (ni * ni)));
    for (double lambda = 400; lambda <= 700; lambda += 5) {
      double R = 0;
      for (const bool s_pol : {true, false}) {
        const auto fresnel_r = [&](size_t a, size_t b) {
          return s_pol ? (n[a] * cosines[a] - n[b] * cosines[b]) / (n[a] * cosines[a] + n[b] * cosines[b])
                       : (n[b] * cosines[a] - n[a] * cosines[b]) / (n[b] * cosines[a] + n[a] * cosines[b]);
        };
        std::complex<double> r = fresnel_r(n.size() - 2, n.size() - 1);  // last layer | substrate
        for (size_t j = n.size() - 2; j >= 1; --j) {
          const double delta = 2 * kPi * n[j] * qhq.layers[j - 1].thickness_nm * cosines[j] / lambda;
          const std::complex<double> phase = std::polar(1.0, -2 * delta);
          const double rj = fresnel_r(j - 1, j);
          r = (rj + r * phase) / (1.0 + rj * r * phase);
        }
        R += 0.5 * std::norm(r);
      }
      const StackResponse code = stack_response(qhq.layers, 1.0, ns, cos0, lambda);
      EXPECT_NEAR(code.reflectance, R, 1e-12) << angle_deg << " deg, " << lambda << " nm";
    }
  }
}

TEST(Coating, LosslessStacksConserveEnergyFromEitherSide) {
  const Coating qhq = quarter_half_quarter_coating(550);
  for (double l : {400.0, 550.0, 720.0})
    for (double theta : {0.0, 0.5, 1.2}) {
      const StackResponse a = stack_response(qhq.layers, 1.0, 1.6, std::cos(theta), l);
      EXPECT_NEAR(a.reflectance + a.transmittance, 1.0, 1e-12);
      // From the glass side, at the angle Snell gives there, the layers met in reverse
      // order: the same reflectance (reciprocity of a lossless stack).
      const double s_glass = std::sin(theta) / 1.6;
      const StackResponse b = stack_response(qhq.layers, 1.6, 1.0, std::sqrt(1 - s_glass * s_glass), l, true);
      EXPECT_NEAR(b.reflectance + b.transmittance, 1.0, 1e-12);
      EXPECT_NEAR(a.reflectance, b.reflectance, 1e-12);
    }
  // Past the critical angle from the glass: R = 1.
  EXPECT_EQ(stack_response(qhq.layers, 1.6, 1.0, std::cos(0.9), 550).reflectance, 1.0);
}

TEST(Coating, SurfacesTakeTheDefaultCoatingOnAirGlassOnly) {
  LensSystem lens(load_lens_file("lenses/dgauss.50mm.dat"), 36.1);
  lens.set_reflections({.max_reflections = 2, .sensor_reflectance = 0, .default_coating = single_layer_coating()});
  int coated = 0;
  for (int i = 0; i < int(lens.surfaces().size()); ++i) {
    const LensSystem::Surface& s = lens.surfaces()[size_t(i)];
    const bool air_glass = (s.ior_in_front == 1) != (s.ior_behind == 1);
    EXPECT_EQ(!s.coating.bare(), air_glass) << i;
    coated += !s.coating.bare();
    // Coated, the reflectance at normal incidence is the quarter-wave's, whichever way.
    if (air_glass) {
      const double ng = std::max(s.ior_in_front, s.ior_behind);
      const double expected = std::pow((ng - 1.38 * 1.38) / (ng + 1.38 * 1.38), 2);
      EXPECT_NEAR(lens.surface_reflectance_at(i, true, 1.0, 550), expected, 1e-12);
      EXPECT_NEAR(lens.surface_reflectance_at(i, false, 1.0, 550), expected, 1e-12);
    }
  }
  EXPECT_EQ(coated, 8);  // 11 surfaces: the stop and two cemented interfaces stay bare
}

}  // namespace
}  // namespace lr
