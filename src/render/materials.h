// BSDFs of the glTF 2.0 metallic-roughness model (glTF spec, appendix B) and texture lookups.
//
// All BSDF directions are in the local shading frame (z = shading normal, on the side wo
// arrives from), unit length, both pointing away from the surface. An opaque surface has
// f = 0 when wo or wi lies below the shading horizon; only glass transmits.
//
//   specular_brdf = D(h) G2(wo, wi) / (4 |n.wo| |n.wi|)         GGX (Trowbridge-Reitz) with
//                                                               Smith height-correlated G2
//   metal         = specular_brdf * (c + (1 - c)(1 - |wo.h|)^5)  Schlick, F0 = base colour c
//   dielectric    = F specular_brdf + c / pi (1 - E(wo)) (1 - E(wi)) / (1 - E_avg),
//                   F = s (F0 + (1 - F0)(1 - |wo.h|)^5), E = albedo of F specular_brdf,
//                   F0 = min(f0(ior) specularColor, 1) per channel (0.04 by default)
//   f             = mix(dielectric, metal, metallic)
// s and specularColor are KHR_materials_specular's factor and colour (1 = glTF core; s = 0:
// pure Lambertian), F90 = s as that extension says (so specularColor 0 still reflects at grazing
// angles). The dielectric
// deviates from the spec's fresnel_mix(F(wo.h)), whose albedo exceeds 1 at grazing angles,
// by scaling the base with the energy the lobe leaves (the albedo scaling KHR_materials_sheen
// uses for its layer), which keeps the albedo <= 1 and exactly 1 for a white base.
// Sampling: one-sample mixture of the GGX visible-normal distribution (Heitz 2018,
// "Sampling the GGX Distribution of Visible Normals") and the cosine lobe.
//
// Glass (KHR_materials_transmission; MTL illum 4-7): the dielectric part splits into an
// opaque share (1 - transmission) and a glass share, the lobe of render/dielectric.h tinted
// by the base colour on transmission (the spec's specular_btdf(baseColor); an MTL material
// tints by its Tf instead, Material::transmission_tint):
//   f = (1 - metallic) ((1 - transmission) dielectric + transmission glass) + metallic metal.
// Delta lobes: at roughness <= kDeltaRoughness the specular reflections (metal, the
// dielectric's layer) and the glass become perfectly smooth: sample_bsdf draws them with
// their discrete probability and flags the sample `delta`; eval_bsdf returns only the
// non-delta lobes (f and pdf of a delta lobe in a given direction are zero), which is
// what light sampling can reach.
#pragma once
#include <numbers>
#include <optional>
#include <vector>

#include "core/vec.h"
#include "render/dielectric.h"
#include "scene/accel.h"
#include "scene/scene.h"
#include "scene/texture.h"

namespace lr {

// Texture lookups (uv transforms, wrap modes, bilinear filtering): scene/texture.h.

// ---- BSDF ----
// Smallest GGX alpha: below it the lobe is so narrow that float D overflows in practice.
inline constexpr float kMinGgxAlpha = 1e-3f;

struct Bsdf {
  Rgb base_color{0.8f, 0.8f, 0.8f};  // diffuse albedo (dielectric) and F0 (metal)
  float metallic = 0;
  float alpha = 1;     // GGX alpha = roughness^2 (glTF), >= kMinGgxAlpha
  float roughness = 1; // perceptual roughness, [0, 1]; <= kDeltaRoughness: delta lobes
  float specular = 1;  // dielectric specular strength s
  // Normal-incidence reflectance of the dielectric layer, ((ior - 1) / (ior + 1))^2
  // (KHR_materials_ior; 0.04 for glTF's default 1.5), and 1 - f0.
  float f0 = 0.04f, one_minus_f0 = 0.96f;
  // The same per channel, min(f0(ior) * specular colour, 1) (KHR_materials_specular); f0 is
  // its largest channel, so the diffuse base is scaled by the largest reflectance, as the
  // spec's fresnel_mix scales it by max_value(F).
  Rgb f0_rgb{0.04f, 0.04f, 0.04f};
  bool f0_tinted = false;  // f0_rgb's channels differ (else f0 holds all three)
  float transmission = 0;  // glass share of the dielectric part, [0, 1]
  float eta = 1.5f;        // the glass lobe's eta (render/dielectric.h)
  bool thin_walled = false;
  Rgb transmission_tint{1, 1, 1};
};

Bsdf make_bsdf(Rgb base_color, float metallic, float roughness, float specular);

// The glass share of a BSDF: `transmission` of the dielectric part, index `ior` with the
// path on the side `entering` says (volumetric glass: eta = ior entering, 1 / ior leaving;
// thin-walled: the interface is the same from both sides), transmission tinted by the base
// colour. Also sets the dielectric layer's f0 from the IOR.
void set_glass(Bsdf& bsdf, float transmission, float ior, bool thin_walled, bool entering);

// Normal-incidence reflectance of a dielectric of index `ior` in air, ((ior - 1) / (ior + 1))^2
// (Fresnel); 1 for ior 0, KHR_materials_ior's infinite index.
float f0_from_ior(float ior);
// The dielectric layer's F0 per channel: min(f0 * specular_color, 1) (KHR_materials_specular).
void set_dielectric_f0(Bsdf& bsdf, float f0, Rgb specular_color);

// GGX normal distribution D(m) for cos(theta_m) = m.z (Walter et al. 2007, eq. 33).
float ggx_d(float alpha, float cos_theta_m);
// Smith Lambda for GGX (Heitz 2014, eq. 72); G1 = 1 / (1 + Lambda).
float ggx_lambda(float alpha, Vec3f w);
// A visible normal for wo (wo.z > 0), density D_wo(m) = G1(wo) max(0, wo.m) D(m) / wo.z.
Vec3f sample_ggx_visible_normal(float alpha, Vec3f wo, Vec2f u);

struct BsdfEval {
  Rgb f;          // BSDF value, no cosine
  float pdf = 0;  // solid-angle density with which sample_bsdf draws wi
};
BsdfEval eval_bsdf(const Bsdf& bsdf, Vec3f wo, Vec3f wi);

struct BsdfSample {
  Vec3f wi;
  Rgb weight;     // f |cos(theta_i)| / pdf
  float pdf = 0;  // solid-angle density; for a delta lobe the probability of choosing it
  bool delta = false;        // from a delta lobe: no MIS against light sampling
  bool transmitted = false;  // wi is below the surface (wi.z < 0)
  float eta_scale = 1;       // eta^2 after a volumetric refraction (the radiance factor), else 1
};
// u_lobe picks the lobe, u the direction. nullopt when the sample has no contribution.
std::optional<BsdfSample> sample_bsdf(const Bsdf& bsdf, Vec3f wo, float u_lobe, Vec2f u);

// The terms that depend only on wo, computed once per path vertex and shared by the
// light sample's evaluation and the BSDF sample.
struct BsdfAtWo {
  Bsdf bsdf;
  Vec3f wo;
  float lambda_o = 0;      // Smith Lambda(wo)
  float es_o = 0;          // dielectric lobe albedo at wo
  float diffuse_norm = 1;  // (1 - E_s(wo)) / (1 - E_s,avg)
  float p_spec = 0;        // probability of sampling the specular lobe
  float inv_4_cos_o = 0;   // 1 / (4 wo.z)
  float inv_vndf_norm = 0; // 1 / ((1 + Lambda(wo)) 4 wo.z): the VNDF reflection pdf is D(h) times this
  int roughness_node = 0;  // albedo-table row below the roughness, and the weight of the next
  float roughness_t = 0;
  float w_dielectric = 1;  // (1 - metallic)(1 - transmission): the opaque dielectric's weight
  bool smooth = false;     // the specular reflection lobes are deltas
  float p_glass = 0;       // probability of sampling the glass lobe ((1 - metallic) transmission)
  GlassLobe glass{};
  // Only the diffuse lobe (no specular layer, metal or glass, a base that is not black): f is
  // base / pi and the pdf cos / pi, and the fields above that only the specular lobe reads
  // are left unset. Most surfaces of an OBJ scene (Kd alone) are this.
  bool lambertian = false;
  // Whether every lobe is a delta: light sampling can contribute nothing.
  bool all_delta() const { return smooth && !(w_dielectric > 0) && (p_glass <= 0 || glass.smooth); }
};
BsdfAtWo prepare_bsdf(const Bsdf& bsdf, Vec3f wo);
BsdfEval eval_bsdf_layered(const BsdfAtWo& prepared, Vec3f wi);  // all but the Lambertian case
// Inline for the Lambertian case, which next-event estimation evaluates at most vertices.
inline BsdfEval eval_bsdf(const BsdfAtWo& prepared, Vec3f wi) {
  if (prepared.lambertian) {
    if (prepared.wo.z <= 0 || wi.z <= 0) return {};
    constexpr float inv_pi = std::numbers::inv_pi_v<float>;
    return {prepared.bsdf.base_color * inv_pi, wi.z * inv_pi};
  }
  return eval_bsdf_layered(prepared, wi);
}
std::optional<BsdfSample> sample_bsdf(const BsdfAtWo& prepared, float u_lobe, Vec2f u);
// The same, with cosine_sample_hemisphere(u) computed by the caller (the path tracer draws
// it with a vertex's numbers, before the hit is known): the same values.
std::optional<BsdfSample> sample_bsdf(const BsdfAtWo& prepared, float u_lobe, Vec2f u, Vec3f cosine_direction);

// The delta lobes toward wo's mirror direction (transmitted = false) or its refracted one
// (true; straight through for thin-walled glass): their f |cos θ_i| over the delta (radiance
// form, so 1/eta^2 after a volumetric refraction), and the probability with which sample_bsdf
// picks them. Zero where there are none (manifold joins, render/manifold.h).
struct DeltaLobes {
  Rgb value{0, 0, 0};
  float probability = 0;
};
DeltaLobes delta_lobes(const BsdfAtWo& prepared, bool transmitted);

// ---- materials against a scene ----
// Emitted radiance of a material at texture coordinates uv (both sets).
Rgb emitted_radiance(const Scene& scene, const Material& material, const Vec2f uv[2]);

// Materials of a scene, resolved once; material -1 is the default grey Lambertian.
class MaterialTable {
 public:
  explicit MaterialTable(const Scene& scene);
  Bsdf bsdf_at(const SurfaceInteraction& si) const;
  // bsdf_at's value where it is the same at every point of the surface (a material without
  // textures or glass, no vertex colour), read in place; else null. The path tracer reads it
  // here: bsdf_at's copy into a temporary, read back at once by prepare_bsdf in wider loads
  // than its stores, waited on store forwarding at every vertex.
  const Bsdf* constant_bsdf_at(const SurfaceInteraction& si) const {
    const int i = si.material;
    const std::optional<Bsdf>& constant =
        i >= 0 && size_t(i) < m_constant_bsdf.size() ? m_constant_bsdf[size_t(i)] : m_default_bsdf;
    return constant && si.vertex_color == Rgb{1, 1, 1} ? &*constant : nullptr;
  }
  bool is_emissive(int material) const;
  Rgb emitted_at(const SurfaceInteraction& si) const;
  const Material& material(int index) const;
  // Whether the material bounds a volume (glass that is not thin-walled): a transmitted
  // path enters it through a front face and leaves it through a back face.
  bool is_volume_boundary(int material) const {
    return material >= 0 && size_t(material) < m_absorption.size() && m_volume[size_t(material)];
  }
  // Beer-Lambert absorption coefficient inside the material's volume, 1/m (KHR_materials_volume:
  // sigma_a = -ln(attenuationColor) / attenuationDistance).
  Rgb absorption(int material) const { return m_absorption[size_t(material)]; }
  // Whether any material transmits (Material::is_glass): without glass no path refracts, and
  // the path tracer leaves out the bookkeeping of media and far-side origins.
  bool has_glass() const { return m_has_glass; }

 private:
  Bsdf bsdf_of(const Material& m, const SurfaceInteraction& si) const;
  std::optional<Bsdf> constant_bsdf(const Material& m) const;

  const Scene& m_scene;
  Material m_default;
  // Per scene material (and the default), the BSDF where it is the same everywhere.
  std::vector<std::optional<Bsdf>> m_constant_bsdf;
  std::optional<Bsdf> m_default_bsdf;
  std::vector<Rgb> m_absorption;  // per scene material
  std::vector<bool> m_volume;
  bool m_has_glass = false;
};

}  // namespace lr
