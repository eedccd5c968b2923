#include "render/dielectric.h"

#include <algorithm>
#include <cmath>

#include "render/materials.h"

namespace lr {

namespace {

struct Node {
  int i0, i1;
  float t;
};
Node node_of(float x, float lo, float hi, int n) {
  const float f = std::clamp((x - lo) / (hi - lo), 0.0f, 1.0f) * float(n - 1);
  const int i0 = std::min(int(f), n - 2);
  return {i0, i0 + 1, f - float(i0)};
}

// 1 / (1 + Lambda(wo) + Lambda(wi)): Smith height-correlated masking-shadowing (Heitz 2014, eq. 99).
float smith_g2(float alpha, float lambda_o, Vec3f wi) { return 1.0f / (1.0f + lambda_o + ggx_lambda(alpha, wi)); }

}  // namespace

float fresnel_dielectric(float cos_i, float eta) {
  const float c = std::clamp(cos_i, 0.0f, 1.0f);
  const float sin2_t = (1.0f - c * c) / (eta * eta);
  if (sin2_t >= 1.0f) return 1.0f;
  const float cos_t = std::sqrt(1.0f - sin2_t);
  const float rs = (c - eta * cos_t) / (c + eta * cos_t);
  const float rp = (eta * c - cos_t) / (eta * c + cos_t);
  return 0.5f * (rs * rs + rp * rp);
}

std::optional<Vec3f> refract(Vec3f w, Vec3f n, float eta) {
  const float cos_i = dot(n, w);
  const float sin2_t = std::max(0.0f, 1.0f - cos_i * cos_i) / (eta * eta);
  if (sin2_t >= 1.0f) return std::nullopt;
  const float cos_t = std::sqrt(1.0f - sin2_t);
  return w * (-1.0f / eta) + n * (cos_i / eta - cos_t);
}

float glass_albedo(float cos_o, float roughness, float eta, bool thin_walled) {
  if (roughness <= kDeltaRoughness) return 1.0f;
  using G = GlassAlbedoGrid;
  const Node c = node_of(cos_o, 0.0f, 1.0f, G::kCos), r = node_of(roughness, 0.0f, 1.0f, G::kRough);
  auto bilerp = [&](const float (&e)[G::kRough][G::kCos]) {
    return (1 - r.t) * ((1 - c.t) * e[r.i0][c.i0] + c.t * e[r.i0][c.i1]) +
           r.t * ((1 - c.t) * e[r.i1][c.i0] + c.t * e[r.i1][c.i1]);
  };
  if (thin_walled) return bilerp(kGlassAlbedoThin);
  const int side = eta >= 1.0f ? 0 : 1;
  const Node k = node_of(side == 0 ? eta : 1.0f / eta, G::kIorMin, G::kIorMax, G::kIor);
  return (1 - k.t) * bilerp(kGlassAlbedoVolume[side][k.i0]) + k.t * bilerp(kGlassAlbedoVolume[side][k.i1]);
}

GlassLobe prepare_glass(float alpha, float roughness, float eta, bool thin_walled, Vec3f wo) {
  GlassLobe g;
  g.alpha = alpha;
  g.eta = eta;
  g.thin_walled = thin_walled;
  g.smooth = roughness <= kDeltaRoughness;
  g.wo = wo;
  if (!g.smooth) {
    g.lambda_o = ggx_lambda(alpha, wo);
    const float e = glass_albedo(wo.z, roughness, eta, thin_walled);
    g.inv_albedo = e > 0 ? 1.0f / e : 1.0f;
  }
  return g;
}

GlassEval eval_glass(const GlassLobe& g, Vec3f wi) {
  const Vec3f wo = g.wo;
  if (g.smooth || !(wo.z > 0) || wi.z == 0) return {};
  // D(h) G1(wo) wo.h / wo.z: the visible-normal density (Heitz 2018, eq. 1).
  auto vndf = [&](Vec3f h) { return ggx_d(g.alpha, h.z) * std::max(0.0f, dot(wo, h)) / (wo.z * (1.0f + g.lambda_o)); };
  if (wi.z > 0 || g.thin_walled) {
    // Reflection, or thin-walled transmission: the reflection mirrored through the surface.
    const bool transmitted = wi.z < 0;
    const Vec3f wr{wi.x, wi.y, std::abs(wi.z)};
    const Vec3f h_sum = wo + wr;
    const float len2 = length_squared(h_sum);
    if (!(len2 > 0)) return {};
    const Vec3f h = h_sum * (1.0f / std::sqrt(len2));
    const float cos_oh = dot(wo, h);
    if (!(cos_oh > 0)) return {};
    const float fr = fresnel_dielectric(cos_oh, g.eta);
    const float share = transmitted ? 1.0f - fr : fr;
    const float d = ggx_d(g.alpha, h.z);
    const float f = share * d * smith_g2(g.alpha, g.lambda_o, wr) / (4.0f * wo.z * wr.z) * g.inv_albedo;
    return {f, share * vndf(h) / (4.0f * cos_oh), transmitted};
  }
  // Volumetric transmission: the generalised half vector wo + eta wi (Walter eq. 16).
  Vec3f h = wo + wi * g.eta;
  const float len2 = length_squared(h);
  if (!(len2 > 0)) return {};
  h = h * (1.0f / std::sqrt(len2));
  if (h.z < 0) h = -h;
  const float cos_oh = dot(wo, h), cos_ih = dot(wi, h);
  if (!(cos_oh > 0) || !(cos_ih < 0)) return {};  // the microfacet faces away from one side
  const float fr = fresnel_dielectric(cos_oh, g.eta);
  if (fr >= 1.0f) return {};
  const float sq = cos_ih + cos_oh / g.eta;
  const float denom = sq * sq;
  if (!(denom > 0)) return {};
  const float d = ggx_d(g.alpha, h.z);
  const float f = (1.0f - fr) * d * smith_g2(g.alpha, g.lambda_o, wi) * std::abs(cos_ih) * cos_oh /
                  (wo.z * std::abs(wi.z) * denom * g.eta * g.eta) * g.inv_albedo;
  const float pdf = (1.0f - fr) * vndf(h) * std::abs(cos_ih) / denom;
  return {f, pdf, true};
}

std::optional<GlassSample> sample_glass(const GlassLobe& g, float u_select, Vec2f u) {
  const Vec3f wo = g.wo;
  if (!(wo.z > 0)) return std::nullopt;
  GlassSample s;
  if (g.smooth) {
    const float fr = fresnel_dielectric(wo.z, g.eta);
    s.delta = true;
    if (u_select < fr) {
      s.wi = {-wo.x, -wo.y, wo.z};
      s.weight = 1;
      s.pdf = fr;
      return s;
    }
    s.transmitted = true;
    s.pdf = 1.0f - fr;
    if (g.thin_walled) {
      s.wi = -wo;
      s.weight = 1;
      return s;
    }
    const auto wt = refract(wo, {0, 0, 1}, g.eta);
    if (!wt) return std::nullopt;  // unreachable: fr = 1 under total internal reflection
    s.wi = *wt;
    s.weight = 1.0f / (g.eta * g.eta);
    s.eta_scale = g.eta * g.eta;
    return s;
  }
  const Vec3f m = sample_ggx_visible_normal(g.alpha, wo, u);
  const float cos_om = dot(wo, m);
  if (!(cos_om > 0)) return std::nullopt;
  const float fr = fresnel_dielectric(cos_om, g.eta);
  const float d = ggx_d(g.alpha, m.z);
  const float vndf = d * cos_om / (wo.z * (1.0f + g.lambda_o));
  const Vec3f wr = m * (2.0f * cos_om) - wo;
  const bool reflect = u_select < fr;
  if (reflect || g.thin_walled) {
    if (!(wr.z > 0)) return std::nullopt;
    const float share = reflect ? fr : 1.0f - fr;
    s.transmitted = !reflect;
    s.wi = reflect ? wr : Vec3f{wr.x, wr.y, -wr.z};
    s.weight = (1.0f + g.lambda_o) * smith_g2(g.alpha, g.lambda_o, wr) * g.inv_albedo;  // G2 / G1
    s.pdf = share * vndf / (4.0f * cos_om);
    return s;
  }
  const auto wt = refract(wo, m, g.eta);
  if (!wt || !(wt->z < 0)) return std::nullopt;
  const float cos_im = dot(*wt, m);
  const float sq = cos_im + cos_om / g.eta;
  s.transmitted = true;
  s.wi = *wt;
  s.weight = (1.0f + g.lambda_o) * smith_g2(g.alpha, g.lambda_o, *wt) * g.inv_albedo / (g.eta * g.eta);
  s.pdf = (1.0f - fr) * vndf * std::abs(cos_im) / (sq * sq);
  s.eta_scale = g.eta * g.eta;
  if (!(s.pdf > 0) || !std::isfinite(s.pdf)) return std::nullopt;
  return s;
}

}  // namespace lr
