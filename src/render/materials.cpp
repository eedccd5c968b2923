#include "render/materials.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/sampling.h"

namespace lr {

namespace {

constexpr float kInvPi = std::numbers::inv_pi_v<float>;

float luminance(Rgb c) { return 0.2126f * c.x + 0.7152f * c.y + 0.0722f * c.z; }

float schlick_weight(float cos_theta) {
  const float m = std::clamp(1.0f - cos_theta, 0.0f, 1.0f);
  const float m2 = m * m;
  return m2 * m2 * m;
}

// Directional albedo of the GGX specular lobe, tabulated over (cos theta_o, roughness):
// e0 = integral of D G2 / (4 cos_o cos_i) cos_i dwi (no Fresnel), e1 the same weighted by
// the Schlick factor (1 - wo.h)^5, so that the dielectric lobe's albedo with
// F = s (0.04 + 0.96 (1 - wo.h)^5) is s (0.04 e0 + 0.96 e1). Computed once by stratified
// visible-normal sampling, where the estimator is G2 / G1 (Heitz 2018, eq. 19).
struct SpecularAlbedoTable {
  static constexpr int kN = 32;
  float e0[kN][kN], e1[kN][kN];  // [roughness node][cos node], nodes at i / (kN - 1)
  float avg0[kN], avg1[kN];      // cosine-weighted hemispherical averages 2 int e(mu) mu dmu

  SpecularAlbedoTable() {
    constexpr int kStrata = 16;
    for (int ri = 0; ri < kN; ++ri) {
      const float r = float(ri) / (kN - 1);
      const float alpha = std::max(r * r, kMinGgxAlpha);
      for (int mi = 0; mi < kN; ++mi) {
        const float mu = std::max(float(mi) / (kN - 1), 1e-3f);
        const Vec3f wo{std::sqrt(1.0f - mu * mu), 0.0f, mu};
        const float lambda_o = ggx_lambda(alpha, wo);
        double s0 = 0, s1 = 0;
        for (int a = 0; a < kStrata; ++a)
          for (int b = 0; b < kStrata; ++b) {
            const Vec3f m = sample_ggx_visible_normal(alpha, wo, {(a + 0.5f) / kStrata, (b + 0.5f) / kStrata});
            const float cos_om = dot(wo, m);
            const Vec3f wi = m * (2.0f * cos_om) - wo;
            if (wi.z <= 0) continue;
            const double g = (1.0 + lambda_o) / (1.0 + lambda_o + ggx_lambda(alpha, wi));
            s0 += g;
            s1 += g * schlick_weight(cos_om);
          }
        e0[ri][mi] = float(s0 / (kStrata * kStrata));
        e1[ri][mi] = float(s1 / (kStrata * kStrata));
      }
      // Exact integral of the piecewise-linear e(mu) times 2 mu, so that the diffuse lobe
      // built on the table conserves energy exactly (up to float rounding).
      double a0 = 0, a1 = 0;
      for (int mi = 0; mi + 1 < kN; ++mi) {
        const double ma = double(mi) / (kN - 1), mb = double(mi + 1) / (kN - 1);
        a0 += (mb - ma) * ((2 * ma + mb) * e0[ri][mi] + (ma + 2 * mb) * e0[ri][mi + 1]) / 3;
        a1 += (mb - ma) * ((2 * ma + mb) * e1[ri][mi] + (ma + 2 * mb) * e1[ri][mi + 1]) / 3;
      }
      avg0[ri] = float(a0);
      avg1[ri] = float(a1);
    }
  }
};

const SpecularAlbedoTable& specular_albedo_table() {
  static const SpecularAlbedoTable table;
  return table;
}

struct TableCoordinate {
  int i0, i1;
  float t;
};
TableCoordinate table_coordinate(float x) {
  constexpr int n = SpecularAlbedoTable::kN;
  const float f = std::clamp(x, 0.0f, 1.0f) * (n - 1);
  const int i0 = std::min(int(f), n - 2);
  return {i0, i0 + 1, f - float(i0)};
}

// Albedo of the dielectric specular lobe at cos_o (roughness coordinate r) and its
// hemispherical average.
float dielectric_specular_albedo(const Bsdf& b, const TableCoordinate& r, float cos_o) {
  if (b.specular <= 0) return 0.0f;
  const SpecularAlbedoTable& t = specular_albedo_table();
  const TableCoordinate m = table_coordinate(cos_o);
  auto lerp2 = [&](const float (&e)[SpecularAlbedoTable::kN][SpecularAlbedoTable::kN]) {
    return (1 - r.t) * ((1 - m.t) * e[r.i0][m.i0] + m.t * e[r.i0][m.i1]) +
           r.t * ((1 - m.t) * e[r.i1][m.i0] + m.t * e[r.i1][m.i1]);
  };
  return b.specular * (b.f0 * lerp2(t.e0) + b.one_minus_f0 * lerp2(t.e1));
}
float dielectric_specular_average(const Bsdf& b, const TableCoordinate& r) {
  if (b.specular <= 0) return 0.0f;
  const SpecularAlbedoTable& t = specular_albedo_table();
  const float a0 = (1 - r.t) * t.avg0[r.i0] + r.t * t.avg0[r.i1];
  const float a1 = (1 - r.t) * t.avg1[r.i0] + r.t * t.avg1[r.i1];
  return b.specular * (b.f0 * a0 + b.one_minus_f0 * a1);
}

// Probability of drawing the specular lobe rather than the diffuse one: the lobes' albedos
// at wo (metal taken as 1); w_dielectric is the opaque dielectric's weight.
float specular_lobe_probability(const Bsdf& b, float w_dielectric, float es_o) {
  const float w_spec = b.metallic + w_dielectric * es_o;
  const float w_diff = w_dielectric * luminance(b.base_color) * (1.0f - es_o);
  const float total = w_spec + w_diff;
  return total > 0 ? w_spec / total : 0.5f;
}

Vec2f texcoord_for(const TextureRef& ref, const Vec2f uv[2]) {
  return transform_uv(ref, uv[ref.texcoord == 1 ? 1 : 0]);
}

}  // namespace

Bsdf make_bsdf(Rgb base_color, float metallic, float roughness, float specular) {
  const float r = std::clamp(roughness, 0.0f, 1.0f);
  return {.base_color = {std::clamp(base_color.x, 0.0f, 1.0f), std::clamp(base_color.y, 0.0f, 1.0f),
                         std::clamp(base_color.z, 0.0f, 1.0f)},
          .metallic = std::clamp(metallic, 0.0f, 1.0f),
          .alpha = std::max(r * r, kMinGgxAlpha),
          .roughness = r,
          .specular = std::clamp(specular, 0.0f, 1.0f)};
}

float ggx_d(float alpha, float cos_theta_m) {
  if (cos_theta_m <= 0) return 0.0f;
  const float a2 = alpha * alpha;
  const float c2 = cos_theta_m * cos_theta_m;
  const float denom = c2 * (a2 - 1.0f) + 1.0f;
  return a2 / (std::numbers::pi_v<float> * denom * denom);
}

float ggx_lambda(float alpha, Vec3f w) {
  const float c2 = w.z * w.z;
  if (c2 <= 0) return 3.0e38f;
  // alpha^2 tan^2(theta), and (sqrt(1 + x) - 1) / 2 written without cancellation.
  const float x = alpha * alpha * std::max(0.0f, 1.0f - c2) / c2;
  return x / (2.0f * (std::sqrt(1.0f + x) + 1.0f));
}

Vec3f sample_ggx_visible_normal(float alpha, Vec3f wo, Vec2f u) {
  // Heitz 2018, listing 1: stretch to the hemisphere configuration, sample the projected
  // disk (warped toward the visible half), unstretch.
  const Vec3f vh = normalize(Vec3f{alpha * wo.x, alpha * wo.y, wo.z});
  const float len2 = vh.x * vh.x + vh.y * vh.y;
  const Vec3f t1 = len2 > 0 ? Vec3f{-vh.y, vh.x, 0} * (1.0f / std::sqrt(len2)) : Vec3f{1, 0, 0};
  const Vec3f t2 = cross(vh, t1);
  const float r = std::sqrt(u.x);
  const float phi = 2.0f * std::numbers::pi_v<float> * u.y;
  const float p1 = r * std::cos(phi);
  float p2 = r * std::sin(phi);
  const float s = 0.5f * (1.0f + vh.z);
  p2 = (1.0f - s) * std::sqrt(std::max(0.0f, 1.0f - p1 * p1)) + s * p2;
  const Vec3f nh = t1 * p1 + t2 * p2 + vh * std::sqrt(std::max(0.0f, 1.0f - p1 * p1 - p2 * p2));
  return normalize(Vec3f{alpha * nh.x, alpha * nh.y, std::max(1e-7f, nh.z)});
}

BsdfAtWo prepare_bsdf(const Bsdf& b, Vec3f wo) {
  // Below the shading horizon nothing scatters (sample_bsdf and the opaque lobes test wo.z).
  if (wo.z <= 0) [[unlikely]] return {.bsdf = b, .wo = wo};
  // One aggregate initialisation: declaring the struct first and assigning its fields made
  // GCC initialise all 148 bytes from a constant (a memcpy call per path vertex) first.
  // The Lambertian case: the general arithmetic below reduces to base / pi exactly (the
  // specular terms are multiplied by 0, p_spec is 0); the lobe's setup is skipped.
  if (b.specular <= 0 && b.metallic <= 0 && b.transmission <= 0 && luminance(b.base_color) > 0)
    return {.bsdf = b, .wo = wo, .smooth = b.roughness <= kDeltaRoughness, .lambertian = true};
  const TableCoordinate r = table_coordinate(b.roughness);
  const float lambda_o = ggx_lambda(b.alpha, wo);
  const float es_o = dielectric_specular_albedo(b, r, wo.z);
  const float w_dielectric = (1.0f - b.metallic) * (1.0f - b.transmission);
  const float inv_4_cos_o = 1.0f / (4.0f * wo.z);
  const bool glass = b.transmission > 0;
  return {.bsdf = b,
          .wo = wo,
          .lambda_o = lambda_o,
          .es_o = es_o,
          .diffuse_norm = b.specular > 0 ? (1.0f - es_o) / (1.0f - dielectric_specular_average(b, r)) : 1.0f,
          .p_spec = specular_lobe_probability(b, w_dielectric, es_o),
          .inv_4_cos_o = inv_4_cos_o,
          .inv_vndf_norm = inv_4_cos_o / (1.0f + lambda_o),
          .roughness_node = r.i0,
          .roughness_t = r.t,
          .w_dielectric = w_dielectric,
          .smooth = b.roughness <= kDeltaRoughness,
          .p_glass = glass ? (1.0f - b.metallic) * b.transmission : 0.0f,
          .glass = glass ? prepare_glass(b.alpha, b.roughness, b.eta, b.thin_walled, wo) : GlassLobe{}};
}

void set_glass(Bsdf& b, float transmission, float ior, bool thin_walled, bool entering) {
  b.transmission = std::clamp(transmission, 0.0f, 1.0f);
  b.thin_walled = thin_walled;
  b.eta = thin_walled || entering ? ior : 1.0f / ior;
  b.transmission_tint = b.base_color;
  if (ior != 1.5f) set_dielectric_f0(b, f0_from_ior(ior), {1, 1, 1});
}

float f0_from_ior(float ior) {
  if (ior == 0) return 1.0f;
  const float r = (ior - 1.0f) / (ior + 1.0f);
  return r * r;
}

void set_dielectric_f0(Bsdf& b, float f0, Rgb specular_color) {
  for (int c = 0; c < 3; ++c) b.f0_rgb[c] = std::clamp(f0 * specular_color[c], 0.0f, 1.0f);
  b.f0 = max_component(b.f0_rgb);
  b.one_minus_f0 = 1.0f - b.f0;
  b.f0_tinted = !(b.f0_rgb.x == b.f0_rgb.y && b.f0_rgb.y == b.f0_rgb.z);
}

namespace {

// The opaque lobes (dielectric layer over the diffuse base, metal), non-delta parts only.
inline BsdfEval eval_opaque(const BsdfAtWo& p, Vec3f wi) {
  const Bsdf& b = p.bsdf;
  const Vec3f wo = p.wo;
  if (wo.z <= 0 || wi.z <= 0) return {};
  const Vec3f h_sum = wo + wi;
  const float h_len2 = length_squared(h_sum);
  if (!(h_len2 > 0)) return {};
  const Vec3f h = h_sum * (1.0f / std::sqrt(h_len2));
  const float cos_oh = std::clamp(dot(wo, h), 0.0f, 1.0f);
  const float d = ggx_d(b.alpha, h.z);
  // D G2 / (4 wo.z wi.z) with G2 = 1 / (1 + Lambda(wo) + Lambda(wi)). With c = wi.z and
  // Lambda(wi) = (sqrt(c^2 + alpha^2 (1 - c^2)) - c) / (2 c) (Heitz 2014, eq. 72) this is
  // 2 D / (4 wo.z) / (c (1 + 2 Lambda(wo)) + sqrt(c^2 + alpha^2 (1 - c^2))): one division,
  // and no cancellation at grazing wi.
  const float c2 = wi.z * wi.z;
  // A smooth layer is a delta lobe: nothing in a given direction.
  const float spec = p.smooth ? 0.0f
                              : 2.0f * d * p.inv_4_cos_o /
                                    (wi.z * (1.0f + 2.0f * p.lambda_o) +
                                     std::sqrt(c2 + b.alpha * b.alpha * std::max(0.0f, 1.0f - c2)));
  const float fw = schlick_weight(cos_oh);
  // f = mix(dielectric, metal, metallic); the branches skip a lobe whose weight is 0.
  Rgb f{0, 0, 0};
  if (b.metallic < 1) {
    // Dielectric: the specular lobe with Schlick's F over a diffuse base scaled by the energy
    // the lobe leaves, (1 - E_s(wo)) (1 - E_s(wi)) / (1 - E_s,avg) (Kelemen & Szirmay-Kalos
    // 2001; Kulla & Conty 2017): reciprocal, and its albedo is E_s(wo) + c (1 - E_s(wo)) <= 1.
    // glTF's fresnel_mix(F(wo.h)) is not energy conserving at grazing angles (albedo > 1).
    const TableCoordinate r{p.roughness_node, p.roughness_node + 1, p.roughness_t};
    const float diffuse_scale =
        b.specular > 0 ? p.diffuse_norm * (1.0f - dielectric_specular_albedo(b, r, wi.z)) : 1.0f;
    if (b.f0_tinted) {
      const Rgb f_dielectric = (b.f0_rgb + (Rgb{1, 1, 1} - b.f0_rgb) * fw) * b.specular;
      f = (b.base_color * (diffuse_scale * kInvPi) + f_dielectric * spec) * p.w_dielectric;
    } else {
      // A grey F0 (every material but a KHR_materials_specular colour): scalar, as it was.
      const float f_dielectric = b.specular * (b.f0 + b.one_minus_f0 * fw);
      f = (b.base_color * (diffuse_scale * kInvPi) + Rgb{1, 1, 1} * (f_dielectric * spec)) * p.w_dielectric;
    }
  }
  if (b.metallic > 0) f += (b.base_color + (Rgb{1, 1, 1} - b.base_color) * fw) * (spec * b.metallic);

  // pdf of the VNDF reflection: D_wo(h) / (4 wo.h) = G1(wo) D(h) / (4 wo.z).
  const float pdf_spec = p.smooth ? 0.0f : d * p.inv_vndf_norm;
  const float pdf = p.p_spec * pdf_spec + (1.0f - p.p_spec) * wi.z * kInvPi;
  return {f, pdf};
}

Rgb glass_tint(const BsdfAtWo& p, bool transmitted) { return transmitted ? p.bsdf.transmission_tint : Rgb{1, 1, 1}; }

// The glass lobe drawn (u_select already rescaled to [0, 1)).
std::optional<BsdfSample> sample_glass_lobe(const BsdfAtWo& p, float u_select, Vec2f u) {
  const std::optional<GlassSample> g = sample_glass(p.glass, u_select, u);
  if (!g) return std::nullopt;
  BsdfSample s{.wi = g->wi, .weight = {}, .pdf = 0, .delta = g->delta, .transmitted = g->transmitted,
               .eta_scale = g->eta_scale};
  // Glass is the only lobe (transmission 1, not metallic): its own weight. A delta lobe has
  // no density in common with the others either. Otherwise the one-sample mixture of all
  // non-delta lobes, as for the opaque lobes.
  // (The glass lobe's weight in f equals its selection probability p_glass, so they cancel.)
  if (g->delta || p.p_glass >= 1) {
    s.weight = glass_tint(p, g->transmitted) * g->weight;
    s.pdf = p.p_glass * g->pdf;
  } else {
    const BsdfEval e = eval_bsdf(p, g->wi);
    if (!(e.pdf > 0)) return std::nullopt;
    s.weight = e.f * (std::abs(g->wi.z) / e.pdf);
    s.pdf = e.pdf;
  }
  if (max_component(s.weight) <= 0 || !is_finite(s.weight)) return std::nullopt;
  return s;
}

// The opaque lobes and the glass lobe.
[[gnu::noinline]] BsdfEval eval_with_glass(const BsdfAtWo& p, Vec3f wi) {
  BsdfEval e = eval_opaque(p, wi);
  const GlassEval g = eval_glass(p.glass, wi);
  e.f += glass_tint(p, g.transmitted) * (g.f * p.p_glass);
  e.pdf = p.p_glass * g.pdf + (1.0f - p.p_glass) * e.pdf;
  return e;
}

}  // namespace

BsdfEval eval_bsdf_layered(const BsdfAtWo& p, Vec3f wi) {
  if (p.p_glass > 0) [[unlikely]] return eval_with_glass(p, wi);
  return eval_opaque(p, wi);
}

BsdfEval eval_bsdf(const Bsdf& b, Vec3f wo, Vec3f wi) { return eval_bsdf(prepare_bsdf(b, wo), wi); }

namespace {

// sample_bsdf with the diffuse lobe's direction from cosine_direction() (cosine_sample_hemisphere(u)
// or the caller's copy of it).
template <class CosineDirection>
std::optional<BsdfSample> sample_bsdf_with(const BsdfAtWo& p, float u_lobe, Vec2f u, CosineDirection cosine_direction) {
  if (p.wo.z <= 0) return std::nullopt;
  if (p.p_glass > 0) {
    if (u_lobe < p.p_glass) return sample_glass_lobe(p, u_lobe / p.p_glass, u);
    u_lobe = (u_lobe - p.p_glass) / (1.0f - p.p_glass);
  }
  const float p_opaque = 1.0f - p.p_glass;
  Vec3f wi;
  if (u_lobe < p.p_spec) {
    if (p.smooth) {
      // Delta reflection: the mirror direction, weight F(wo) / (probability of the lobe).
      const Bsdf& b = p.bsdf;
      const float fw = schlick_weight(p.wo.z);
      Rgb f{0, 0, 0};
      if (p.w_dielectric > 0)
        f = b.f0_tinted ? (b.f0_rgb + (Rgb{1, 1, 1} - b.f0_rgb) * fw) * (b.specular * p.w_dielectric)
                        : Rgb{1, 1, 1} * (b.specular * (b.f0 + b.one_minus_f0 * fw) * p.w_dielectric);
      if (b.metallic > 0) f += (b.base_color + (Rgb{1, 1, 1} - b.base_color) * fw) * b.metallic;
      const float pdf = p.p_spec * p_opaque;
      if (!(pdf > 0) || max_component(f) <= 0) return std::nullopt;
      return BsdfSample{.wi = {-p.wo.x, -p.wo.y, p.wo.z}, .weight = f * (1.0f / pdf), .pdf = pdf, .delta = true};
    }
    const Vec3f m = sample_ggx_visible_normal(p.bsdf.alpha, p.wo, u);
    wi = m * (2.0f * dot(p.wo, m)) - p.wo;
  } else {
    wi = cosine_direction();
  }
  if (wi.z <= 0) return std::nullopt;
  const BsdfEval e = eval_bsdf(p, wi);
  if (!(e.pdf > 0) || max_component(e.f) <= 0) return std::nullopt;
  return BsdfSample{wi, e.f * (wi.z / e.pdf), e.pdf};
}

}  // namespace

std::optional<BsdfSample> sample_bsdf(const BsdfAtWo& p, float u_lobe, Vec2f u) {
  return sample_bsdf_with(p, u_lobe, u, [u] { return cosine_sample_hemisphere(u); });
}

std::optional<BsdfSample> sample_bsdf(const BsdfAtWo& p, float u_lobe, Vec2f u, Vec3f cosine_direction) {
  return sample_bsdf_with(p, u_lobe, u, [cosine_direction] { return cosine_direction; });
}

DeltaLobes delta_lobes(const BsdfAtWo& p, bool transmitted) {
  DeltaLobes d;
  if (p.wo.z <= 0) return d;
  // The glass lobe's value in f equals its selection probability p_glass (sample_glass_lobe).
  if (p.p_glass > 0 && p.glass.smooth) {
    const float fr = fresnel_dielectric(p.wo.z, p.glass.eta);
    const float share = transmitted ? 1.0f - fr : fr;
    const float radiance = transmitted && !p.glass.thin_walled ? 1.0f / (p.glass.eta * p.glass.eta) : 1.0f;
    d.value = glass_tint(p, transmitted) * (p.p_glass * share * radiance);
    d.probability = p.p_glass * share;
  }
  if (!transmitted && p.smooth) {
    // The opaque delta reflection (sample_bsdf's): F(wo), picked with p_spec of the opaque share.
    const Bsdf& b = p.bsdf;
    const float fw = schlick_weight(p.wo.z);
    if (p.w_dielectric > 0)
      d.value += b.f0_tinted ? (b.f0_rgb + (Rgb{1, 1, 1} - b.f0_rgb) * fw) * (b.specular * p.w_dielectric)
                             : Rgb{1, 1, 1} * (b.specular * (b.f0 + b.one_minus_f0 * fw) * p.w_dielectric);
    if (b.metallic > 0) d.value += (b.base_color + (Rgb{1, 1, 1} - b.base_color) * fw) * b.metallic;
    d.probability += p.p_spec * (1.0f - p.p_glass);
  }
  return d;
}

std::optional<BsdfSample> sample_bsdf(const Bsdf& b, Vec3f wo, float u_lobe, Vec2f u) {
  return sample_bsdf(prepare_bsdf(b, wo), u_lobe, u);
}

Rgb emitted_radiance(const Scene& scene, const Material& m, const Vec2f uv[2]) {
  Rgb e = m.emissive;
  if (m.emissive_texture.present()) {
    const auto t = lookup_texture(scene.textures[size_t(m.emissive_texture.texture)], texcoord_for(m.emissive_texture, uv));
    e *= Rgb{t[0], t[1], t[2]};
  }
  return e;
}

MaterialTable::MaterialTable(const Scene& scene) : m_scene(scene) {
  m_default.name = "default";
  m_default.base_color = {0.8f, 0.8f, 0.8f};
  m_default.specular = 0;  // the default is grey Lambertian
  for (const Material& m : scene.materials) {
    // The dielectric layer's albedo table (only a specular layer reads it): built now, not
    // inside the first render tile, and not at all for a scene without one.
    if (m.specular > 0) specular_albedo_table();
    const bool volume = m.is_glass() && !m.thin_walled;
    Rgb sigma{0, 0, 0};
    if (volume && m.attenuation_distance_m > 0 && std::isfinite(m.attenuation_distance_m))
      for (int c = 0; c < 3; ++c) {
        // A channel with attenuation colour 0 absorbs everything: a large finite coefficient.
        const float t = std::clamp(m.attenuation_color[c], 1e-30f, 1.0f);
        sigma[c] = -std::log(t) / m.attenuation_distance_m;
      }
    m_absorption.push_back(sigma);
    m_volume.push_back(volume);
    m_has_glass = m_has_glass || m.is_glass();
    m_constant_bsdf.push_back(constant_bsdf(m));
  }
  m_default_bsdf = constant_bsdf(m_default);
}

const Material& MaterialTable::material(int index) const {
  return index >= 0 && size_t(index) < m_scene.materials.size() ? m_scene.materials[size_t(index)] : m_default;
}

bool MaterialTable::is_emissive(int index) const { return material(index).is_emissive(); }

Rgb MaterialTable::emitted_at(const SurfaceInteraction& si) const {
  return emitted_radiance(m_scene, material(si.material), si.uv);
}

Bsdf MaterialTable::bsdf_at(const SurfaceInteraction& si) const {
  if (const Bsdf* constant = constant_bsdf_at(si)) return *constant;
  return bsdf_of(material(si.material), si);
}

// A material without textures or glass has the same BSDF at every point of a surface without
// vertex colours: bsdf_of's arithmetic once, not at every path vertex.
std::optional<Bsdf> MaterialTable::constant_bsdf(const Material& m) const {
  const bool textured = m.base_color_texture.present() || m.metallic_roughness_texture.present() ||
                        m.roughness_texture.present() || m.metallic_texture.present() ||
                        m.specular_texture.present() || m.specular_color_texture.present();
  if (textured || m.transmission > 0 || m.ior != 1.5f) return std::nullopt;
  return bsdf_of(m, SurfaceInteraction{});
}

Bsdf MaterialTable::bsdf_of(const Material& m, const SurfaceInteraction& si) const {
  Rgb base = m.base_color * si.vertex_color;
  float metallic = m.metallic, roughness = m.roughness, specular = m.specular;
  Rgb specular_color = m.specular_color;
  auto lookup = [&](const TextureRef& ref) {
    return lookup_texture(m_scene.textures[size_t(ref.texture)], texcoord_for(ref, si.uv));
  };
  if (m.base_color_texture.present()) {
    const auto t = lookup(m.base_color_texture);
    base *= Rgb{t[0], t[1], t[2]};
  }
  if (m.metallic_roughness_texture.present()) {
    const auto t = lookup(m.metallic_roughness_texture);
    roughness *= t[1];
    metallic *= t[2];
  }
  if (m.roughness_texture.present()) roughness *= lookup(m.roughness_texture)[0];
  if (m.metallic_texture.present()) metallic *= lookup(m.metallic_texture)[0];
  if (m.specular_texture.present()) specular *= lookup(m.specular_texture)[3];
  if (m.specular_color_texture.present()) {
    const auto t = lookup(m.specular_color_texture);
    specular_color *= Rgb{t[0], t[1], t[2]};
  }
  Bsdf b = make_bsdf(base, metallic, roughness, specular);
  if (m.transmission > 0 || m.ior != 1.5f) {
    float transmission = m.transmission;
    if (m.transmission_texture.present())
      transmission *= lookup_texture(m_scene.textures[size_t(m.transmission_texture.texture)],
                                     texcoord_for(m.transmission_texture, si.uv))[0];
    set_glass(b, transmission, m.ior, m.thin_walled, si.front_face);
    if (m.transmission_tint) b.transmission_tint = *m.transmission_tint;
  }
  // KHR_materials_specular: F0 = min(f0(ior) specularColor, 1), F90 = specularFactor.
  if (specular_color != Rgb{1, 1, 1}) set_dielectric_f0(b, f0_from_ior(m.ior), specular_color);
  return b;
}

}  // namespace lr
