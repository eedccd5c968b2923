// BSDFs against integrals computed here, independently of the renderer's sampling code:
// directional albedo by Monte Carlo with the test's own sampler (a 50/50 mixture of
// classic GGX normal sampling (Walter et al. 2007, eq. 35) and the cosine lobe),
// Lambertian albedo, white-furnace energy bounds, and consistency of sample_bsdf / pdf
// with eval_bsdf bin by bin.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "core/rng.h"
#include "core/sampling.h"
#include "render/materials.h"

namespace lr {
namespace {

constexpr float kPi = std::numbers::pi_v<float>;

// A direction at polar angle theta; the azimuth 0.3 keeps mirror directions off bin edges.
Vec3f direction_at_theta(float theta) {
  return {std::sin(theta) * std::cos(0.3f), std::sin(theta) * std::sin(0.3f), std::cos(theta)};
}

struct Estimate {
  double mean = 0, stderr_ = 0;
};

// The test's own importance sampler over the hemisphere: half the samples reflect wo about a
// normal drawn from D(m) cos(theta_m), half are cosine-weighted. Returns wi and its density.
struct MixtureSampler {
  float alpha;
  Vec3f wo;
  Vec3f sample(Pcg32& rng, float* pdf) const {
    Vec3f wi;
    const float u0 = rng.next_float(), u1 = rng.next_float(), u2 = rng.next_float();
    if (u0 < 0.5f) {
      const float tan2 = alpha * alpha * u1 / std::max(1e-12f, 1.0f - u1);
      const float cos_t = 1.0f / std::sqrt(1.0f + tan2);
      const float sin_t = std::sqrt(std::max(0.0f, 1.0f - cos_t * cos_t));
      const float phi = 2.0f * kPi * u2;
      const Vec3f m{sin_t * std::cos(phi), sin_t * std::sin(phi), cos_t};
      wi = m * (2.0f * dot(wo, m)) - wo;
    } else {
      wi = cosine_sample_hemisphere({u1, u2});
    }
    *pdf = density(wi);
    return wi;
  }
  float density(Vec3f wi) const {
    if (wi.z <= 0) return 0.0f;
    const Vec3f h = normalize(wo + wi);
    const float a2 = alpha * alpha;
    const float c2 = h.z * h.z;
    const float d = a2 / (kPi * (c2 * (a2 - 1) + 1) * (c2 * (a2 - 1) + 1));
    const float pdf_spec = dot(wo, h) > 0 ? d * h.z / (4.0f * dot(wo, h)) : 0.0f;
    return 0.5f * pdf_spec + 0.5f * wi.z / kPi;
  }
};

// Directional albedo integral of f cos over the hemisphere, per RGB channel 0.
template <class Fn>
Estimate integrate(const Bsdf& b, Vec3f wo, int n, uint64_t seed, Fn weight_fn) {
  MixtureSampler s{b.alpha, wo};
  Pcg32 rng(seed);
  double sum = 0, sum2 = 0;
  for (int i = 0; i < n; ++i) {
    float pdf = 0;
    const Vec3f wi = s.sample(rng, &pdf);
    double v = 0;
    if (pdf > 0 && wi.z > 0) v = weight_fn(wi) / double(pdf);
    sum += v;
    sum2 += v * v;
  }
  const double mean = sum / n;
  return {mean, std::sqrt(std::max(0.0, sum2 / n - mean * mean) / n)};
}

Estimate albedo(const Bsdf& b, Vec3f wo, int channel, int n = 200000, uint64_t seed = 7) {
  return integrate(b, wo, n, seed, [&](Vec3f wi) { return double(eval_bsdf(b, wo, wi).f[channel]) * wi.z; });
}

TEST(Bsdf, SmoothMetalIsTheMicrofacetFormula) {
  // A white metal (F = 1): f = D(h) G2(wo, wi) / (4 cos_o cos_i), evaluated here in double
  // from Walter et al. 2007 eq. 33 (D) and Heitz 2014 eqs. 72 and 99 (height-correlated G2).
  for (const float roughness : {0.2f, 0.5f, 0.9f}) {
    const Bsdf b = make_bsdf({1, 1, 1}, 1.0f, roughness, 1.0f);
    const double a2 = double(b.alpha) * b.alpha;
    auto lambda = [&](Vec3f w) {
      const double c2 = double(w.z) * w.z;
      return (std::sqrt(1.0 + a2 * (1.0 - c2) / c2) - 1.0) / 2.0;
    };
    for (const float theta_o : {0.1f, 0.7f, 1.3f, 1.55f})
      for (const float theta_i : {0.05f, 0.6f, 1.2f, 1.56f}) {
        const Vec3f wo = direction_at_theta(theta_o);
        const Vec3f wi{std::sin(theta_i) * std::cos(2.0f), std::sin(theta_i) * std::sin(2.0f), std::cos(theta_i)};
        const Vec3d h = normalize(vec_cast<double>(wo) + vec_cast<double>(wi));
        const double t = h.z * h.z * (a2 - 1.0) + 1.0;
        const double d = a2 / (std::numbers::pi * t * t);
        const double g2 = 1.0 / (1.0 + lambda(wo) + lambda(wi));
        const double expected = d * g2 / (4.0 * double(wo.z) * double(wi.z));
        EXPECT_NEAR(eval_bsdf(b, wo, wi).f.x, expected, 1e-4 * expected + 1e-6)
            << "roughness " << roughness << " theta_o " << theta_o << " theta_i " << theta_i;
      }
  }
}

TEST(Bsdf, LambertianReflectsItsAlbedo) {
  const Bsdf b = make_bsdf({0.3f, 0.6f, 0.9f}, 0.0f, 0.7f, 0.0f);
  for (float theta : {0.0f, 0.7f, 1.4f}) {
    const Vec3f wo = direction_at_theta(theta);
    for (int c = 0; c < 3; ++c) {
      const Estimate e = albedo(b, wo, c, 50000);
      EXPECT_NEAR(e.mean, (Rgb{0.3f, 0.6f, 0.9f})[c], 4 * e.stderr_ + 1e-4) << "theta " << theta << " channel " << c;
    }
    // Pointwise too: f = albedo / pi.
    EXPECT_NEAR(eval_bsdf(b, wo, normalize(Vec3f{0.3f, -0.2f, 0.9f})).f.y, 0.6f / kPi, 1e-6f);
  }
}

// Metal with F0 = 1 is a white furnace for the microfacet model: its albedo is the
// single-scattering GGX albedo, <= 1, and close to 1 when the surface is smooth (the known
// multiple-scattering loss grows with roughness; Kulla & Conty 2017, fig. 2).
TEST(Bsdf, GgxWhiteFurnaceNeverExceedsOneAndIsNearOneWhenSmooth) {
  for (float roughness : {0.05f, 0.1f, 0.3f, 0.5f, 0.7f, 1.0f}) {
    const Bsdf b = make_bsdf({1, 1, 1}, 1.0f, roughness, 1.0f);
    for (float theta_deg : {0.0f, 30.0f, 60.0f, 80.0f}) {
      const Estimate e = albedo(b, direction_at_theta(theta_deg * kPi / 180), 0);
      EXPECT_LE(e.mean, 1.0 + 4 * e.stderr_) << "roughness " << roughness << " theta " << theta_deg;
      if (roughness <= 0.1f && theta_deg <= 60) {
        EXPECT_GE(e.mean, 0.98) << "roughness " << roughness << " theta " << theta_deg;
      }
      // Single scattering loses more as the surface gets rougher; at roughness 0.5 it still
      // keeps > 85% at moderate angles (Kulla & Conty 2017, fig. 2), at roughness 1 only
      // ~31% at normal incidence (quadrature of D G2 / (4 cos_o) for alpha = 1: 0.3069).
      if (roughness <= 0.5f && theta_deg <= 60) {
        EXPECT_GE(e.mean, 0.85) << "roughness " << roughness << " theta " << theta_deg;
      }
      if (roughness == 1.0f && theta_deg == 0.0f) {
        EXPECT_NEAR(e.mean, 0.3069, 4 * e.stderr_ + 2e-3);
      }
    }
  }
}

TEST(Bsdf, DielectricLayeringConservesEnergy) {
  for (float roughness : {0.05f, 0.3f, 0.6f, 1.0f}) {
    const Bsdf b = make_bsdf({1, 1, 1}, 0.0f, roughness, 1.0f);
    for (float theta_deg : {0.0f, 45.0f, 75.0f, 85.0f}) {
      const Estimate e = albedo(b, direction_at_theta(theta_deg * kPi / 180), 0);
      // A white base takes exactly the energy the specular lobe leaves: albedo 1 (to the
      // accuracy of the tabulated lobe albedo).
      EXPECT_LE(e.mean, 1.0 + 4 * e.stderr_ + 2e-3) << "roughness " << roughness << " theta " << theta_deg;
      EXPECT_GE(e.mean, 1.0 - 4 * e.stderr_ - 1e-2) << "roughness " << roughness << " theta " << theta_deg;
    }
    // Half-metal mixes: still bounded by one.
    const Bsdf half = make_bsdf({1, 1, 1}, 0.5f, roughness, 1.0f);
    const Estimate e = albedo(half, direction_at_theta(1.0f), 0);
    EXPECT_LE(e.mean, 1.0 + 4 * e.stderr_ + 2e-3);
    // A grey base: the specular albedo plus c times the rest, < 1.
    const Bsdf grey = make_bsdf({0.5f, 0.5f, 0.5f}, 0.0f, roughness, 1.0f);
    const Estimate g = albedo(grey, direction_at_theta(1.3f), 0);
    EXPECT_LT(g.mean, 1.0);
  }
}

TEST(Bsdf, IsReciprocal) {
  const Bsdf b = make_bsdf({0.9f, 0.5f, 0.2f}, 0.4f, 0.35f, 1.0f);
  Pcg32 rng(3);
  for (int i = 0; i < 100; ++i) {
    const Vec3f a = cosine_sample_hemisphere({rng.next_float(), rng.next_float()});
    const Vec3f c = cosine_sample_hemisphere({rng.next_float(), rng.next_float()});
    const Rgb f1 = eval_bsdf(b, a, c).f, f2 = eval_bsdf(b, c, a).f;
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(f1[k], f2[k], 1e-4f * std::max(1.0f, f1[k]));
  }
}

TEST(Bsdf, BelowTheHorizonIsBlack) {
  const Bsdf b = make_bsdf({1, 1, 1}, 0.0f, 0.5f, 1.0f);
  EXPECT_EQ(eval_bsdf(b, {0, 0, 1}, normalize(Vec3f{0.1f, 0, -1})).f.x, 0.0f);
  EXPECT_EQ(eval_bsdf(b, normalize(Vec3f{0.1f, 0, -1}), {0, 0, 1}).f.x, 0.0f);
  EXPECT_FALSE(sample_bsdf(b, normalize(Vec3f{0.1f, 0, -1}), 0.5f, {0.5f, 0.5f}).has_value());
}

struct SamplingCase {
  Rgb base;
  float metallic, roughness, specular, theta;
};

// The density sample_bsdf reports integrates (by the test's own sampler) to the fraction
// of samples it accepts: VNDF reflections that fall below the horizon are rejected, so
// the total is 1 minus that fraction, which grows at grazing angles and high roughness.
TEST(BsdfSampling, PdfIntegratesToAcceptedFraction) {
  for (const SamplingCase& c : {SamplingCase{{0.8f, 0.8f, 0.8f}, 0.0f, 0.5f, 1.0f, 0.5f},
                                SamplingCase{{0.9f, 0.6f, 0.3f}, 1.0f, 0.3f, 1.0f, 1.0f},
                                SamplingCase{{0.5f, 0.5f, 0.5f}, 0.5f, 0.1f, 1.0f, 0.2f},
                                SamplingCase{{0.5f, 0.5f, 0.5f}, 1.0f, 0.8f, 1.0f, 1.3f}}) {
    const Bsdf b = make_bsdf(c.base, c.metallic, c.roughness, c.specular);
    const Vec3f wo = direction_at_theta(c.theta);
    const Estimate e = integrate(b, wo, 200000, 11, [&](Vec3f wi) { return double(eval_bsdf(b, wo, wi).pdf); });
    constexpr int n = 200000;
    Pcg32 rng(13);
    int accepted = 0;
    for (int i = 0; i < n; ++i)
      accepted += sample_bsdf(b, wo, rng.next_float(), {rng.next_float(), rng.next_float()}).has_value();
    const double p = double(accepted) / n;
    const double se = std::sqrt(e.stderr_ * e.stderr_ + p * (1 - p) / n);
    EXPECT_NEAR(e.mean, p, 4.5 * se) << "roughness " << c.roughness << " metallic " << c.metallic;
    EXPECT_GT(p, 0.8);
  }
}

// sample_bsdf's weights f cos / pdf, binned by direction, estimate the same integrals as the
// test's independent estimator: the density really drawn is the density reported. z-test
// per bin, |z| < 4.5 (two-sided p ~ 7e-6 per bin, 40 bins per case).
TEST(BsdfSampling, SampledWeightsMatchIndependentIntegralPerBin) {
  constexpr int kBinsCos = 5, kBinsPhi = 8, kBins = kBinsCos * kBinsPhi;
  auto bin_of = [](Vec3f wi) {
    float phi = std::atan2(wi.y, wi.x);
    if (phi < 0) phi += 2 * kPi;
    const int i = std::min(int(wi.z * kBinsCos), kBinsCos - 1);
    const int j = std::min(int(phi / (2 * kPi) * kBinsPhi), kBinsPhi - 1);
    return i * kBinsPhi + j;
  };
  for (const SamplingCase& c : {SamplingCase{{0.8f, 0.8f, 0.8f}, 0.0f, 0.5f, 1.0f, 0.6f},
                                SamplingCase{{0.9f, 0.6f, 0.3f}, 1.0f, 0.3f, 1.0f, 1.0f},
                                SamplingCase{{0.4f, 0.7f, 0.5f}, 0.3f, 0.15f, 1.0f, 0.3f},
                                SamplingCase{{0.6f, 0.6f, 0.6f}, 0.0f, 0.05f, 1.0f, 1.2f}}) {
    const Bsdf b = make_bsdf(c.base, c.metallic, c.roughness, c.specular);
    const Vec3f wo = direction_at_theta(c.theta);
    constexpr int n = 400000;
    std::vector<double> s_sum(kBins), s_sum2(kBins), r_sum(kBins), r_sum2(kBins);
    Pcg32 rng(5);
    for (int i = 0; i < n; ++i) {
      const auto bs = sample_bsdf(b, wo, rng.next_float(), {rng.next_float(), rng.next_float()});
      if (!bs) continue;
      const double v = bs->weight.y;
      s_sum[size_t(bin_of(bs->wi))] += v;
      s_sum2[size_t(bin_of(bs->wi))] += v * v;
      // The reported pdf is the density eval reports for the same direction.
      if (i % 97 == 0) {
        const BsdfEval e = eval_bsdf(b, wo, bs->wi);
        ASSERT_NEAR(e.pdf, bs->pdf, 1e-5f * bs->pdf);
      }
    }
    MixtureSampler mix{b.alpha, wo};
    for (int i = 0; i < n; ++i) {
      float pdf = 0;
      const Vec3f wi = mix.sample(rng, &pdf);
      if (!(pdf > 0) || wi.z <= 0) continue;
      const double v = double(eval_bsdf(b, wo, wi).f.y) * wi.z / pdf;
      r_sum[size_t(bin_of(wi))] += v;
      r_sum2[size_t(bin_of(wi))] += v * v;
    }
    for (int k = 0; k < kBins; ++k) {
      const double ms = s_sum[size_t(k)] / n, mr = r_sum[size_t(k)] / n;
      const double vs = (s_sum2[size_t(k)] / n - ms * ms) / n, vr = (r_sum2[size_t(k)] / n - mr * mr) / n;
      const double se = std::sqrt(std::max(0.0, vs + vr));
      EXPECT_LE(std::abs(ms - mr), 4.5 * se + 1e-6) << "roughness " << c.roughness << " metallic " << c.metallic
                                                     << " bin " << k << " sampled " << ms << " reference " << mr;
    }
  }
}

}  // namespace
}  // namespace lr

namespace lr {
namespace {

// Textures feed the BSDF as glTF says: base colour = factor x texel (texture transform and
// TEXCOORD set honoured), roughness = factor x G, metallic = factor x B.
TEST(MaterialTable, TexturesModulateFactors) {
  Scene scene;
  Texture colour;  // 2x1: left red, right blue
  colour.width = 2;
  colour.height = 1;
  colour.channels = 3;
  colour.texels = {1, 0, 0, 0, 0, 1};
  colour.nearest = true;
  scene.textures.push_back(colour);
  Texture mr;  // 1x1: G = 0.5 roughness, B = 0.25 metallic
  mr.width = 1;
  mr.height = 1;
  mr.channels = 3;
  mr.texels = {0, 0.5f, 0.25f};
  scene.textures.push_back(mr);
  Material m;
  m.base_color = {0.5f, 0.5f, 0.5f};
  m.base_color_texture.texture = 0;
  m.base_color_texture.texcoord = 1;
  // u' = u + 0.5: shifts the lookup by half the image (KHR_texture_transform offset).
  m.base_color_texture.uv_transform[2] = 0.5f;
  m.roughness = 0.8f;
  m.metallic = 1.0f;
  m.metallic_roughness_texture.texture = 1;
  scene.materials.push_back(m);
  const MaterialTable table(scene);
  SurfaceInteraction si;
  si.material = 0;
  si.uv[0] = {0.9f, 0.5f};  // would be blue, but the material reads TEXCOORD_1
  si.uv[1] = {0.2f, 0.5f};  // + 0.5 -> u = 0.7: the right (blue) texel
  const Bsdf b = table.bsdf_at(si);
  EXPECT_FLOAT_EQ(b.base_color.x, 0.0f);
  EXPECT_FLOAT_EQ(b.base_color.z, 0.5f);
  EXPECT_FLOAT_EQ(b.roughness, 0.4f);
  EXPECT_FLOAT_EQ(b.alpha, 0.16f);
  EXPECT_FLOAT_EQ(b.metallic, 0.25f);
  si.uv[1] = {0.7f, 0.5f};  // + 0.5 -> 1.2, wraps (REPEAT) to 0.2: red
  EXPECT_FLOAT_EQ(table.bsdf_at(si).base_color.x, 0.5f);
  // The default material (-1) is grey Lambertian.
  si.material = -1;
  const Bsdf d = table.bsdf_at(si);
  EXPECT_FLOAT_EQ(d.specular, 0.0f);
  EXPECT_FLOAT_EQ(d.base_color.y, 0.8f);
}

}  // namespace
}  // namespace lr
