// Glass and mirrors against results computed here, independently of the renderer's code:
// the Fresnel equations and Snell's law in double, Walter et al.'s rough-dielectric BSDF
// written out in double and integrated with the test's own sampler, energy conservation of
// the sampled lobes, and finite values at grazing angles.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "core/rng.h"
#include "render/dielectric.h"
#include "render/materials.h"

namespace lr {
namespace {

constexpr double kPi = std::numbers::pi;

Vec3f direction_at_theta(double theta) {
  return vec_cast<float>(Vec3d{std::sin(theta) * std::cos(0.3), std::sin(theta) * std::sin(0.3), std::cos(theta)});
}

// The Fresnel equations for unpolarised light from the medium of index n1 into n2 at
// incidence angle theta_i (Hecht, Optics, eqs. 4.42-4.43), in double.
double fresnel_reference(double theta_i, double n1, double n2) {
  const double sin_t = n1 / n2 * std::sin(theta_i);
  if (sin_t >= 1) return 1;
  const double ci = std::cos(theta_i), ct = std::sqrt(1 - sin_t * sin_t);
  const double rs = (n1 * ci - n2 * ct) / (n1 * ci + n2 * ct);
  const double rp = (n2 * ci - n1 * ct) / (n2 * ci + n1 * ct);
  return 0.5 * (rs * rs + rp * rp);
}

TEST(Fresnel, MatchesTheFresnelEquationsAtNormalIncidenceAndSixtyDegrees) {
  // Normal incidence: ((n - 1) / (n + 1))^2 = 0.04 for n = 1.5.
  EXPECT_NEAR(fresnel_dielectric(1.0f, 1.5f), 0.04, 1e-6);
  EXPECT_NEAR(fresnel_reference(0.0, 1.0, 1.5), 0.04, 1e-12);
  const double sixty = kPi / 3;
  EXPECT_NEAR(fresnel_dielectric(float(std::cos(sixty)), 1.5f), fresnel_reference(sixty, 1.0, 1.5), 1e-6);
  EXPECT_NEAR(fresnel_reference(sixty, 1.0, 1.5), 0.0892, 1e-4);  // the tabulated value for crown glass
  EXPECT_NEAR(fresnel_dielectric(float(std::cos(sixty)), 1.33f), fresnel_reference(sixty, 1.0, 1.33), 1e-6);
  // From inside: below the critical angle asin(1/1.5) = 41.8 degrees partial, beyond it total.
  EXPECT_NEAR(fresnel_dielectric(float(std::cos(0.5)), 1 / 1.5f), fresnel_reference(0.5, 1.5, 1.0), 1e-6);
  EXPECT_EQ(fresnel_dielectric(float(std::cos(sixty)), 1 / 1.5f), 1.0f);
  EXPECT_EQ(fresnel_dielectric(0.0f, 1.5f), 1.0f);  // grazing
}

// Smooth glass reflects with probability F and otherwise refracts by Snell's law; the
// weights are 1 for the reflection and 1/eta^2 for the refraction (radiance form).
TEST(SmoothGlass, ReflectsFresnelFractionAndRefractsBySnell) {
  for (const double theta : {0.0, kPi / 3, 0.5}) {
    for (const float eta : {1.5f, 1 / 1.5f}) {
      Bsdf b = make_bsdf({1, 1, 1}, 0, 0, 1);
      set_glass(b, 1, 1.5f, false, eta > 1);
      const Vec3f wo = direction_at_theta(theta);
      const BsdfAtWo p = prepare_bsdf(b, wo);
      EXPECT_TRUE(p.all_delta());
      EXPECT_EQ(eval_bsdf(p, {0, 0, -1}).f.x, 0.0f);  // deltas: nothing in a given direction
      Pcg32 rng(3);
      constexpr int n = 100000;
      int reflected = 0;
      for (int i = 0; i < n; ++i) {
        const auto s = sample_bsdf(p, rng.next_float(), {rng.next_float(), rng.next_float()});
        ASSERT_TRUE(s.has_value());
        ASSERT_TRUE(s->delta);
        if (!s->transmitted) {
          ++reflected;
          EXPECT_NEAR(s->wi.x, -wo.x, 1e-6f);
          EXPECT_NEAR(s->wi.z, wo.z, 1e-6f);
          EXPECT_FLOAT_EQ(s->weight.x, 1.0f);
        } else {
          const double sin_i = std::hypot(wo.x, wo.y), sin_t = std::hypot(s->wi.x, s->wi.y);
          EXPECT_NEAR(sin_i, eta * sin_t, 1e-5);  // n_near sin_i = n_far sin_t
          EXPECT_LT(s->wi.z, 0.0f);
          EXPECT_NEAR(s->weight.x, 1.0 / (double(eta) * eta), 1e-5);
          EXPECT_NEAR(s->eta_scale, double(eta) * eta, 1e-5);
        }
      }
      const double f = eta > 1 ? fresnel_reference(theta, 1.0, 1.5) : fresnel_reference(theta, 1.5, 1.0);
      EXPECT_NEAR(double(reflected) / n, f, 4.5 * std::sqrt(f * (1 - f) / n) + 1e-6) << "theta " << theta;
    }
  }
}

TEST(SmoothGlass, ThinWalledTransmitsStraightThrough) {
  Bsdf b = make_bsdf({0.5f, 1, 1}, 0, 0, 1);
  set_glass(b, 1, 1.5f, true, false);
  const Vec3f wo = direction_at_theta(0.7);
  const BsdfAtWo p = prepare_bsdf(b, wo);
  const auto s = sample_bsdf(p, 0.99f, {0.5f, 0.5f});
  ASSERT_TRUE(s && s->transmitted);
  EXPECT_NEAR(s->wi.x, -wo.x, 1e-6f);
  EXPECT_NEAR(s->wi.z, -wo.z, 1e-6f);
  EXPECT_FLOAT_EQ(s->weight.x, 0.5f);  // tinted by the base colour, no eta factor
  EXPECT_FLOAT_EQ(s->weight.y, 1.0f);
}

TEST(Mirror, SmoothMetalIsADeltaMirrorWithSchlickReflectance) {
  const Bsdf b = make_bsdf({1, 0.5f, 0.2f}, 1, 0, 1);
  for (const double theta : {0.0, 1.0, 1.5}) {
    const Vec3f wo = direction_at_theta(theta);
    const BsdfAtWo p = prepare_bsdf(b, wo);
    EXPECT_TRUE(p.all_delta());
    const auto s = sample_bsdf(p, 0.3f, {0.1f, 0.9f});
    ASSERT_TRUE(s.has_value());
    EXPECT_TRUE(s->delta);
    EXPECT_NEAR(s->wi.x, -wo.x, 1e-6f);
    EXPECT_NEAR(s->wi.z, wo.z, 1e-6f);
    const double fw = std::pow(1 - std::cos(theta), 5);
    EXPECT_NEAR(s->weight.x, 1.0, 1e-6);
    EXPECT_NEAR(s->weight.y, 0.5 + 0.5 * fw, 1e-5);
    EXPECT_NEAR(s->weight.z, 0.2 + 0.8 * fw, 1e-5);
    EXPECT_EQ(eval_bsdf(p, normalize(Vec3f{0.1f, 0.2f, 0.9f})).f.y, 0.0f);
  }
}

// ---- rough glass: Walter et al. 2007 in double, integrated independently ----

double ggx_d_ref(double alpha, Vec3d h) {
  if (h.z <= 0) return 0;
  const double a2 = alpha * alpha, c2 = h.z * h.z;
  const double t = c2 * (a2 - 1) + 1;
  return a2 / (kPi * t * t);
}
double lambda_ref(double alpha, Vec3d w) {
  const double c2 = w.z * w.z;
  return (std::sqrt(1 + alpha * alpha * (1 - c2) / c2) - 1) / 2;
}

struct RoughGlassRef {
  double alpha, eta;  // eta = n_far / n_near
  Vec3d wo;
  // f(wo, wi) in the energy form (Walter eqs. 20 and 21; no 1/eta^2 radiance factor).
  double f(Vec3d wi) const {
    const double g2 = 1 / (1 + lambda_ref(alpha, wo) + lambda_ref(alpha, wi));
    if (wi.z > 0) {
      const Vec3d h = normalize(wo + wi);
      const double theta = std::acos(std::min(1.0, dot(wo, h)));
      const double fr = eta > 1 ? fresnel_reference(theta, 1, eta) : fresnel_reference(theta, 1 / eta, 1);
      return fr * ggx_d_ref(alpha, h) * g2 / (4 * wo.z * wi.z);
    }
    Vec3d h = normalize(wo + wi * eta);
    if (h.z < 0) h = -h;
    const double oh = dot(wo, h), ih = dot(wi, h);
    if (oh <= 0 || ih >= 0) return 0;
    const double theta = std::acos(std::min(1.0, oh));
    const double fr = eta > 1 ? fresnel_reference(theta, 1, eta) : fresnel_reference(theta, 1 / eta, 1);
    const double den = oh + eta * ih;
    return std::abs(oh * ih) / (wo.z * std::abs(wi.z)) * eta * eta * (1 - fr) * g2 * ggx_d_ref(alpha, h) / (den * den);
  }
  // Directional albedo by the test's own sampler: microfacet normals from D(m) m.z (Walter
  // eqs. 35-36), then reflection or refraction with probability 1/2, the density by the
  // Jacobians of Walter eqs. 14 and 17.
  double albedo(int n, uint64_t seed) const {
    Pcg32 rng(seed);
    double sum = 0;
    for (int i = 0; i < n; ++i) {
      const double u1 = rng.next_double(), u2 = rng.next_double();
      const double tan2 = alpha * alpha * u1 / (1 - u1);
      const double cm = 1 / std::sqrt(1 + tan2), sm = std::sqrt(std::max(0.0, 1 - cm * cm));
      const Vec3d m{sm * std::cos(2 * kPi * u2), sm * std::sin(2 * kPi * u2), cm};
      const double om = dot(wo, m);
      if (om <= 0) continue;
      // A reflection below the surface or a refraction above it contributes nothing (so
      // that each side's density comes from one strategy only).
      Vec3d wi;
      if (rng.next_double() < 0.5) {
        wi = m * (2 * om) - wo;
        if (wi.z <= 0) continue;
      } else {
        const double s2 = (1 - om * om) / (eta * eta);
        if (s2 >= 1) continue;
        wi = wo * (-1 / eta) + m * (om / eta - std::sqrt(1 - s2));
        if (wi.z >= 0) continue;
      }
      const double p = pdf(wi);
      if (p > 0) sum += f(wi) * std::abs(wi.z) / p;
    }
    return sum / n;
  }
  double pdf(Vec3d wi) const {
    double p = 0;
    if (wi.z > 0) {
      const Vec3d h = normalize(wo + wi);
      if (dot(wo, h) > 0) p += 0.5 * ggx_d_ref(alpha, h) * h.z / (4 * dot(wo, h));
    } else {
      Vec3d h = normalize(wo + wi * eta);
      if (h.z < 0) h = -h;
      const double oh = dot(wo, h), ih = dot(wi, h);
      const double den = oh + eta * ih;
      if (oh > 0 && ih < 0) p += 0.5 * ggx_d_ref(alpha, h) * h.z * eta * eta * std::abs(ih) / (den * den);
    }
    return p;
  }
};

// The renderer's rough glass is Walter's BSDF divided by its directional albedo E(wo): the
// ratio to the formula is one constant per wo, and 1 / that constant is the albedo the
// test integrates on its own (within 1.5%: the renderer's tabulation and this estimate).
TEST(RoughGlass, IsWalterBsdfDividedByItsIndependentlyIntegratedAlbedo) {
  for (const double roughness : {0.1, 0.3, 0.6, 1.0})
    for (const double eta : {1.5, 1 / 1.5})
      for (const double theta : {0.0, 0.6, 1.1, 1.4}) {
        const double alpha = roughness * roughness;
        const Vec3f wo = direction_at_theta(theta);
        const RoughGlassRef ref{alpha, eta, vec_cast<double>(wo)};
        const double e = ref.albedo(200000, 5);
        const GlassLobe g = prepare_glass(float(alpha), float(roughness), float(eta), false, wo);
        int compared = 0;
        Pcg32 rng(9);
        for (int i = 0; i < 64; ++i) {
          const auto s = sample_glass(g, rng.next_float(), {rng.next_float(), rng.next_float()});
          if (!s) continue;
          const double walter = ref.f(vec_cast<double>(s->wi));
          if (!(walter > 1e-3)) continue;
          const GlassEval ev = eval_glass(g, s->wi);
          const double ours = ev.f * (ev.transmitted ? eta * eta : 1.0);
          EXPECT_NEAR(ours * e, walter, 0.015 * walter)
              << "roughness " << roughness << " eta " << eta << " theta " << theta << " albedo " << e;
          EXPECT_NEAR(ev.pdf, s->pdf, 1e-2 * s->pdf);  // float h from wo + wi vs the sampled m
          ++compared;
        }
        EXPECT_GT(compared, 20);
      }
}

// White furnace for the lobe: the sampled weights (energy form: transmitted radiance times
// eta^2) average to 1 within 2% for roughness 0.1 to 1, entering and leaving, up to 80
// degrees: the energy lost to single scattering (up to ~15% at roughness 1, measured by
// the test above) is compensated. Energy stays <= 1 + 2% everywhere.
TEST(RoughGlass, SampledEnergyIsOneWithinTwoPercent) {
  for (const float roughness : {0.1f, 0.2f, 0.4f, 0.7f, 1.0f})
    for (const bool thin : {false, true})
      for (const float eta : {1.5f, 1 / 1.5f, 1.33f})
        for (const double theta_deg : {0.0, 30.0, 60.0, 80.0}) {
          if (thin && eta < 1) continue;
          Bsdf b = make_bsdf({1, 1, 1}, 0, roughness, 1);
          set_glass(b, 1, eta > 1 ? eta : 1 / eta, thin, eta > 1);
          const BsdfAtWo p = prepare_bsdf(b, direction_at_theta(theta_deg * kPi / 180));
          Pcg32 rng(17);
          constexpr int n = 40000;
          double sum = 0, sum2 = 0;
          for (int i = 0; i < n; ++i) {
            const auto s = sample_bsdf(p, rng.next_float(), {rng.next_float(), rng.next_float()});
            const double v = s ? double(s->weight.x) * s->eta_scale : 0.0;
            ASSERT_TRUE(std::isfinite(v));
            sum += v;
            sum2 += v * v;
          }
          const double mean = sum / n, se = std::sqrt(std::max(0.0, sum2 / n - mean * mean) / n);
          EXPECT_NEAR(mean, 1.0, 0.02 + 4 * se)
              << "roughness " << roughness << " thin " << thin << " eta " << eta << " theta " << theta_deg;
        }
}

// Light sampling sees what BSDF sampling draws: the density sample_bsdf reports is the one
// eval_bsdf gives for the same direction, on both sides, for glass alone and mixed with
// the opaque lobes (transmission 0.5, metallic 0.2).
TEST(RoughGlass, SampledDensityIsTheEvaluatedDensity) {
  for (const float transmission : {1.0f, 0.5f}) {
    Bsdf b = make_bsdf({0.9f, 0.8f, 0.7f}, transmission < 1 ? 0.2f : 0.0f, 0.4f, 1);
    set_glass(b, transmission, 1.5f, false, true);
    const BsdfAtWo p = prepare_bsdf(b, direction_at_theta(0.8));
    Pcg32 rng(21);
    int below = 0;
    for (int i = 0; i < 2000; ++i) {
      const auto s = sample_bsdf(p, rng.next_float(), {rng.next_float(), rng.next_float()});
      if (!s) continue;
      below += s->wi.z < 0;
      const BsdfEval e = eval_bsdf(p, s->wi);
      ASSERT_NEAR(e.pdf, s->pdf, 1e-3f * s->pdf);
      const Rgb w = e.f * (std::abs(s->wi.z) / e.pdf);
      for (int c = 0; c < 3; ++c) ASSERT_NEAR(w[c], s->weight[c], 1e-3f * std::max(1.0f, s->weight[c]));
    }
    EXPECT_GT(below, 500);
  }
}

TEST(Glass, NoNanAtGrazingAngles) {
  for (const float roughness : {0.0f, 0.05f, 0.5f, 1.0f})
    for (const bool thin : {false, true})
      for (const bool entering : {true, false}) {
        Bsdf b = make_bsdf({1, 1, 1}, 0, roughness, 1);
        set_glass(b, 1, 1.5f, thin, entering);
        for (const float z : {1e-7f, 1e-4f, 0.01f}) {
          const Vec3f wo = normalize(Vec3f{1, 0, z});
          const BsdfAtWo p = prepare_bsdf(b, wo);
          Pcg32 rng(4);
          for (int i = 0; i < 2000; ++i) {
            const auto s = sample_bsdf(p, rng.next_float(), {rng.next_float(), rng.next_float()});
            if (!s) continue;
            ASSERT_TRUE(is_finite(s->weight) && std::isfinite(s->pdf)) << roughness << " " << z;
            const BsdfEval e = eval_bsdf(p, s->wi);
            ASSERT_TRUE(is_finite(e.f) && std::isfinite(e.pdf));
          }
          const BsdfEval e = eval_bsdf(p, normalize(Vec3f{-1, 0.1f, -1e-6f}));
          ASSERT_TRUE(is_finite(e.f) && std::isfinite(e.pdf));
        }
      }
}

}  // namespace
}  // namespace lr
