#include "render/lights.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "core/error.h"
#include "scene/texture.h"

namespace lr {

namespace {

constexpr float kPi = std::numbers::pi_v<float>;
constexpr float kInfinity = std::numeric_limits<float>::infinity();
// Environment importance map: at most this many cells (each the max over its texels).
constexpr int kMaxEnvCellsU = 1024, kMaxEnvCellsV = 512;

float luminance(Rgb c) { return 0.2126f * c.x + 0.7152f * c.y + 0.0722f * c.z; }

Vec3f to_vec3f(Vec3d v) { return {float(v.x), float(v.y), float(v.z)}; }

// KHR_lights_punctual recommended range window: smooth cutoff to zero at `range`.
float range_attenuation(float distance, float range) {
  if (range <= 0) return 1.0f;
  const float r = distance / range;
  const float r4 = (r * r) * (r * r);
  return std::clamp(1.0f - r4, 0.0f, 1.0f);
}

// KHR_lights_punctual spot cone: (saturate(cos * scale + offset))^2.
float spot_attenuation(const PunctualLight& l, Vec3f light_to_point) {
  const float cos_outer = std::cos(l.outer_cone_rad), cos_inner = std::cos(l.inner_cone_rad);
  const float scale = 1.0f / std::max(0.001f, cos_inner - cos_outer);
  const float offset = -cos_outer * scale;
  const float t = std::clamp(dot(normalize(l.direction), light_to_point) * scale + offset, 0.0f, 1.0f);
  return t * t;
}

Rgb env_texel(const Texture& t, int x, int y) {
  const auto v = fetch_texel(t, x, y);
  return {v[0], v[1], v[2]};
}

// Bilinear lookup of a lat-long image: u wraps around (phi is periodic), v clamps at the poles.
// Out of line: inlined, it would make every call of eval_environment, constant ones
// included, save and restore the registers it needs.
[[gnu::noinline]] Rgb lookup_latlong(const Texture& t, Vec2f uv) {
  const float fx = uv.x * float(t.width) - 0.5f, fy = uv.y * float(t.height) - 0.5f;
  const float x0f = std::floor(fx), y0f = std::floor(fy);
  const float ax = fx - x0f, ay = fy - y0f;
  const int xi = int(x0f), yi = int(y0f);
  const int x0 = (xi + t.width) % t.width, x1 = (xi + 1) % t.width;
  const int y0 = std::clamp(yi, 0, t.height - 1), y1 = std::clamp(yi + 1, 0, t.height - 1);
  return (env_texel(t, x0, y0) * (1 - ax) + env_texel(t, x1, y0) * ax) * (1 - ay) +
         (env_texel(t, x0, y1) * (1 - ax) + env_texel(t, x1, y1) * ax) * ay;
}

}  // namespace

Vec3f direction_from_latlong(Vec2f uv) {
  const float phi = 2.0f * kPi * uv.x, theta = kPi * uv.y;
  const float s = std::sin(theta);
  return {s * std::sin(phi), std::cos(theta), -s * std::cos(phi)};
}

Vec2f latlong_from_direction(Vec3f d) {
  float phi = std::atan2(d.x, -d.z);
  if (phi < 0) phi += 2.0f * kPi;
  const float theta = std::acos(std::clamp(d.y, -1.0f, 1.0f));
  return {std::min(phi * (0.5f / kPi), 0x1.fffffep-1f), std::min(theta / kPi, 0x1.fffffep-1f)};
}

LightSet::LightSet(const Scene& scene, Vec3f bounds_min, Vec3f bounds_max) : m_scene(scene) {
  std::vector<double> power;
  m_first_triangle_of_instance.assign(scene.instances.size(), -1);
  std::vector<Rgb> texture_mean(scene.textures.size(), Rgb{-1, -1, -1});
  for (size_t ii = 0; ii < scene.instances.size(); ++ii) {
    const MeshInstance& inst = scene.instances[ii];
    if (inst.mesh < 0 || size_t(inst.mesh) >= scene.meshes.size()) continue;
    const Mesh& mesh = scene.meshes[size_t(inst.mesh)];
    if (mesh.material < 0 || size_t(mesh.material) >= scene.materials.size()) continue;
    const Material& mat = scene.materials[size_t(mesh.material)];
    if (!mat.is_emissive()) continue;
    Rgb radiance = mat.emissive;
    if (mat.emissive_texture.present()) {
      Rgb& mean = texture_mean[size_t(mat.emissive_texture.texture)];
      if (mean.x < 0) mean = mean_texel(scene.textures[size_t(mat.emissive_texture.texture)]);
      radiance *= mean;
    }
    // An emitter with non-finite radiance cannot be importance-sampled; it still shows when hit.
    const float lum = std::isfinite(luminance(radiance)) ? luminance(radiance) : 0.0f;
    // glTF: a transform with negative determinant reverses the winding order.
    const float winding = inst.world_from_object.determinant3x3() < 0 ? -1.0f : 1.0f;
    m_first_triangle_of_instance[ii] = int64_t(m_triangles.size());
    const size_t n_tri = mesh.indices.size() / 3;
    for (size_t t = 0; t < n_tri; ++t) {
      EmissiveTriangle tri;
      Vec3f p[3];
      for (int k = 0; k < 3; ++k) {
        const uint32_t vi = mesh.indices[3 * t + size_t(k)];
        p[k] = to_vec3f(inst.world_from_object.apply_point(vec_cast<double>(mesh.positions[vi])));
        for (int set = 0; set < 2; ++set)
          tri.uv[set][k] = mesh.texcoords[set].empty() ? Vec2f{0, 0} : mesh.texcoords[set][vi];
      }
      tri.p0 = p[0];
      tri.e1 = p[1] - p[0];
      tri.e2 = p[2] - p[0];
      const Vec3f c = cross(tri.e1, tri.e2);
      const float len = length(c);
      tri.area = 0.5f * len;
      tri.inv_area = tri.area > 0 ? 1.0f / tri.area : 0.0f;
      tri.normal = len > 0 ? c * (winding / len) : Vec3f{0, 0, 1};
      tri.material = mesh.material;
      tri.double_sided = mat.double_sided && mat.emits_both_sides;
      tri.textured = mat.emissive_texture.present();
      tri.radiance = mat.emissive;
      m_triangles.push_back(tri);
      power.push_back(double(lum) * double(tri.area) * std::numbers::pi * (tri.double_sided ? 2.0 : 1.0));
    }
  }

  const Vec3f extent = bounds_max - bounds_min;
  const float scene_radius = is_finite(extent) ? 0.5f * length(extent) : 0.0f;
  m_scene_centre = is_finite(extent) ? (bounds_min + bounds_max) * 0.5f : Vec3f{0, 0, 0};
  m_scene_radius = scene_radius;
  for (const PunctualLight& l : scene.lights) {
    const double i = double(luminance(l.color)) * double(l.intensity);
    double p = 0;
    switch (l.type) {
      case PunctualLight::Type::Point: p = 4.0 * std::numbers::pi * i; break;
      case PunctualLight::Type::Spot:
        p = 2.0 * std::numbers::pi * i * (1.0 - 0.5 * (std::cos(l.inner_cone_rad) + std::cos(l.outer_cone_rad)));
        break;
      case PunctualLight::Type::Directional:
        p = std::numbers::pi * double(scene_radius) * double(scene_radius) * i;
        break;
    }
    m_punctual.push_back(&l);
    power.push_back(std::isfinite(p) && p > 0 ? p : 0.0);
  }

  const bool any_local = !power.empty() && std::any_of(power.begin(), power.end(), [](double p) { return p > 0; });
  if (any_local) m_selection = Distribution1D(power, /*guided=*/true);

  const Environment& env = scene.environment;
  m_has_environment = env.present();
  if (m_has_environment && env.texture >= 0 && scene.textures[size_t(env.texture)].width > 0 &&
      scene.textures[size_t(env.texture)].height > 0 && scene.textures[size_t(env.texture)].channels > 0) {
    m_env_texture = &scene.textures[size_t(env.texture)];
    const Texture& t = *m_env_texture;
    const int nu = std::min(t.width, kMaxEnvCellsU), nv = std::min(t.height, kMaxEnvCellsV);
    std::vector<double> weights(size_t(nu) * size_t(nv));
    for (int cv = 0; cv < nv; ++cv) {
      // Texels covering the cell, widened by one: bilinear lookups reach the neighbours, and a
      // cell must not get zero density where eval_environment is non-zero.
      const int y0 = cv * t.height / nv - 1, y1 = (cv + 1) * t.height / nv;
      const double sin_theta = std::sin(std::numbers::pi * (cv + 0.5) / nv);
      for (int cu = 0; cu < nu; ++cu) {
        const int x0 = cu * t.width / nu - 1, x1 = (cu + 1) * t.width / nu;
        float max_lum = 0;
        for (int y = y0; y <= y1; ++y)
          for (int x = x0; x <= x1; ++x) {
            const int yy = std::clamp(y, 0, t.height - 1), xx = ((x % t.width) + t.width) % t.width;
            const float lum = luminance(env_texel(t, xx, yy));
            if (std::isfinite(lum)) max_lum = std::max(max_lum, lum);
          }
        weights[size_t(cv) * size_t(nu) + size_t(cu)] = double(max_lum) * sin_theta;
      }
    }
    m_env_distribution = Distribution2D(weights, size_t(nu), size_t(nv));
    if (!(m_env_distribution.total() > 0)) m_has_environment = false;  // black image
  }
  m_environment_probability = m_has_environment ? (any_local ? 0.5f : 1.0f) : 0.0f;
  if (m_selection.size() > 0)
    for (size_t i = 0; i < m_triangles.size(); ++i)
      m_triangles[i].selection = (1.0f - m_environment_probability) * float(m_selection.pmf(i));
}

Rgb LightSet::triangle_radiance(const EmissiveTriangle& tri, const Vec2f uv[2]) const {
  return tri.textured ? emitted_radiance(m_scene, m_scene.materials[size_t(tri.material)], uv) : tri.radiance;
}

Rgb LightSet::eval_environment(Vec3f d) const {
  if (!m_has_environment) return {};
  const Environment& env = m_scene.environment;
  if (!m_env_texture) return env.constant * env.scale;
  return lookup_latlong(*m_env_texture, latlong_from_direction(d)) * env.scale;
}

float LightSet::pdf_environment(Vec3f n, Vec3f d) const {
  if (!m_has_environment) return 0.0f;
  if (!m_env_texture) return m_environment_probability * std::max(0.0f, dot(n, d)) * std::numbers::inv_pi_v<float>;
  const Vec2f uv = latlong_from_direction(d);
  const float sin_theta = std::sin(kPi * uv.y);
  if (sin_theta <= 0) return 0.0f;
  const double pdf_uv = m_env_distribution.pdf({uv.x, uv.y});
  // du dv = d omega / (2 pi^2 sin theta).
  return m_environment_probability * float(pdf_uv / (2.0 * std::numbers::pi * std::numbers::pi * double(sin_theta)));
}

Rgb LightSet::emitted_at_hit(uint32_t instance, uint32_t triangle, const Vec2f uv[2], Vec3f toward_viewer) const {
  if (instance >= m_first_triangle_of_instance.size() || m_first_triangle_of_instance[instance] < 0) {
    return {};
  }
  const EmissiveTriangle& tri = m_triangles[size_t(m_first_triangle_of_instance[instance]) + triangle];
  if (!tri.double_sided && dot(tri.normal, toward_viewer) <= 0) return {};
  return triangle_radiance(tri, uv);
}

float LightSet::pdf_emitter_hit(uint32_t instance, uint32_t triangle, Vec3f from, Vec3f p) const {
  if (instance >= m_first_triangle_of_instance.size() || m_first_triangle_of_instance[instance] < 0) return 0.0f;
  const EmissiveTriangle& tri = m_triangles[size_t(m_first_triangle_of_instance[instance]) + triangle];
  if (!(tri.selection > 0)) return 0.0f;
  const Vec3f d = p - from;
  const float dist2 = length_squared(d);
  const float cos_l = std::abs(dot(tri.normal, d)) / std::sqrt(dist2);
  if (!(cos_l > 0) || !(tri.area > 0)) return 0.0f;
  return tri.selection * dist2 / (cos_l * tri.area);
}

LightSample LightSet::sample(Vec3f p, Vec3f n, float u_select, Vec2f u) const {
  return sample_in_frame(p, Framef::from_normal(n), u_select, u);
}

LightSample LightSet::sample_in_frame(Vec3f p, const Framef& frame, float u_select, Vec2f u) const {
  return sample_chosen(choose(u_select, u), p, frame, u_select, u);
}

LightSample LightSet::sample_other(const LightChoice& choice, Vec3f p, const Framef& frame, float u_select,
                                   Vec2f u) const {
  LightSample s;
  if (u_select < m_environment_probability) {
    if (!m_env_texture) {
      const Vec3f local = cosine_sample_hemisphere(u);
      if (local.z <= 0) return s;
      s.wi = normalize(frame.to_world(local));
      s.pdf = m_environment_probability * local.z * std::numbers::inv_pi_v<float>;
    } else {
      double pdf_uv = 0;
      const Vec2d uv = m_env_distribution.sample({u.x, u.y}, &pdf_uv);
      const float sin_theta = std::sin(kPi * float(uv.y));
      if (!(pdf_uv > 0) || sin_theta <= 0) return s;
      s.wi = direction_from_latlong({float(uv.x), float(uv.y)});
      s.pdf = m_environment_probability *
              float(pdf_uv / (2.0 * std::numbers::pi * std::numbers::pi * double(sin_theta)));
    }
    s.li = eval_environment(s.wi);
    s.distance = kInfinity;
    return s;
  }
  if (!choice.punctual) return s;  // no local light
  const PunctualLight& l = *choice.punctual;
  const Rgb intensity = l.color * l.intensity;
  s.delta = true;
  s.pdf = choice.selection;
  if (l.type == PunctualLight::Type::Directional) {
    s.wi = normalize(-l.direction);
    s.li = intensity;
    s.distance = kInfinity;
    return s;
  }
  const Vec3f d = l.position - p;
  const float dist2 = length_squared(d);
  if (!(dist2 > 0)) return LightSample{};
  const float dist = std::sqrt(dist2);
  s.wi = d * (1.0f / dist);
  s.distance = dist;
  float attenuation = range_attenuation(dist, l.range) / dist2;
  if (l.type == PunctualLight::Type::Spot) attenuation *= spot_attenuation(l, -s.wi);
  s.li = intensity * attenuation;
  return s;
}


// u_select over [0, 1): the environment's share first, then the others' selection.
bool LightSet::picks_distant(float u_select) const {
  if (u_select < m_environment_probability) return true;
  if (m_selection.size() == 0) return false;
  const float u_local = (u_select - m_environment_probability) / (1.0f - m_environment_probability);
  const size_t index = m_selection.sample_discrete(double(u_local));
  return index >= m_triangles.size() && m_punctual[index - m_triangles.size()]->type == PunctualLight::Type::Directional;
}

std::optional<DistantLightRay> LightSet::sample_distant(float u_select, Vec2f u_direction, Vec2f u_disk) const {
  if (!(m_scene_radius > 0)) return std::nullopt;
  Vec3f toward_light;  // unit, from the scene toward the light
  Rgb radiance_over_pdf;
  float pdf_direction = 0;
  bool delta_direction = false;
  if (u_select < m_environment_probability) {
    if (!m_env_texture) {
      toward_light = uniform_sample_sphere(u_direction);
      pdf_direction = m_environment_probability / (4.0f * kPi);
      radiance_over_pdf = eval_environment(toward_light) * (4.0f * kPi / m_environment_probability);
    } else {
      double pdf_uv = 0;
      const Vec2d uv = m_env_distribution.sample({u_direction.x, u_direction.y}, &pdf_uv);
      const float sin_theta = std::sin(kPi * float(uv.y));
      if (!(pdf_uv > 0) || sin_theta <= 0) return std::nullopt;
      toward_light = direction_from_latlong({float(uv.x), float(uv.y)});
      pdf_direction = m_environment_probability *
                      float(pdf_uv / (2.0 * std::numbers::pi * std::numbers::pi * double(sin_theta)));
      radiance_over_pdf = eval_environment(toward_light) / pdf_direction;
    }
  } else {
    const float u_local = (u_select - m_environment_probability) / (1.0f - m_environment_probability);
    double pmf = 0;
    const size_t index = m_selection.sample_discrete(double(u_local), &pmf);
    const PunctualLight& l = *m_punctual[index - m_triangles.size()];
    if (!(pmf > 0)) return std::nullopt;
    toward_light = normalize(-l.direction);
    // A delta in direction: its irradiance over the selection probability.
    pdf_direction = (1.0f - m_environment_probability) * float(pmf);
    delta_direction = true;
    radiance_over_pdf = l.color * (l.intensity / pdf_direction);
  }
  const Framef frame = Framef::from_normal(toward_light);
  const Vec2d d = concentric_sample_disk({u_disk.x, u_disk.y});
  const Vec3f on_disk = m_scene_centre + toward_light * m_scene_radius +
                        frame.to_world({float(d.x) * m_scene_radius, float(d.y) * m_scene_radius, 0.0f});
  return DistantLightRay{on_disk, -toward_light, radiance_over_pdf * (kPi * m_scene_radius * m_scene_radius),
                         pdf_direction, delta_direction};
}

std::optional<LightOrigin> LightSet::sample_origin(float u_select, Vec2f u) const {
  if (m_selection.size() == 0 || u_select < m_environment_probability) return std::nullopt;
  const float u_local = (u_select - m_environment_probability) / (1.0f - m_environment_probability);
  double pmf = 0;
  const size_t index = m_selection.sample_discrete(double(u_local), &pmf);
  if (!(pmf > 0)) return std::nullopt;
  pmf *= double(1.0f - m_environment_probability);
  LightOrigin o;
  if (index < m_triangles.size()) {
    const EmissiveTriangle& tri = m_triangles[index];
    if (!(tri.area > 0)) return std::nullopt;
    const Vec2f b = uniform_sample_triangle(u);
    o.position = tri.p0 + tri.e1 * b.x + tri.e2 * b.y;
    o.normal = tri.normal;
    o.pdf = float(pmf) * tri.inv_area;
    o.triangle = int(index);
    if (tri.textured) {
      Vec2f uv[2];
      const float b0 = 1.0f - b.x - b.y;
      for (int set = 0; set < 2; ++set) uv[set] = tri.uv[set][0] * b0 + tri.uv[set][1] * b.x + tri.uv[set][2] * b.y;
      o.radiance = triangle_radiance(tri, uv);
    } else {
      o.radiance = tri.radiance;
    }
    return o;
  }
  const PunctualLight& l = *m_punctual[index - m_triangles.size()];
  if (l.type == PunctualLight::Type::Directional) return std::nullopt;
  o.position = l.position;
  o.pdf = float(pmf);
  o.punctual = &l;
  return o;
}

Rgb LightSet::emitted_from(const LightOrigin& o, Vec3f direction, float distance) const {
  if (o.punctual == nullptr) {
    const float cos_l = dot(o.normal, direction);
    if (cos_l == 0 || (cos_l < 0 && !m_triangles[size_t(o.triangle)].double_sided)) return {};
    return o.radiance;
  }
  const PunctualLight& l = *o.punctual;
  float attenuation = range_attenuation(distance, l.range);
  if (l.type == PunctualLight::Type::Spot) attenuation *= spot_attenuation(l, direction);
  return l.color * (l.intensity * attenuation);
}

std::optional<LightDirection> LightSet::sample_direction(const LightOrigin& o, Vec2f u) const {
  if (o.punctual == nullptr) {
    Vec3f n = o.normal;
    float side_probability = 1;
    if (m_triangles[size_t(o.triangle)].double_sided) {
      // The first coordinate picks the side and is stretched back over [0, 1).
      side_probability = 0.5f;
      if (u.x < 0.5f) {
        u.x *= 2.0f;
      } else {
        u.x = std::min(2.0f * u.x - 1.0f, 0x1.fffffep-1f);
        n = -n;
      }
    }
    const Vec3f local = cosine_sample_hemisphere(u);
    if (!(local.z > 0)) return std::nullopt;
    return LightDirection{normalize(Framef::from_normal(n).to_world(local)),
                          side_probability * local.z * std::numbers::inv_pi_v<float>};
  }
  const PunctualLight& l = *o.punctual;
  if (l.type == PunctualLight::Type::Point) return LightDirection{uniform_sample_sphere(u), 0.25f * std::numbers::inv_pi_v<float>};
  // Spot: uniform over the outer cone's solid angle 2 pi (1 - cos_outer); the attenuation
  // is in emitted_from.
  const float cos_outer = std::cos(std::min(l.outer_cone_rad, kPi));
  const float cos_theta = 1.0f - u.x * (1.0f - cos_outer);
  const float sin_theta = std::sqrt(std::max(0.0f, 1.0f - cos_theta * cos_theta));
  const float phi = 2.0f * kPi * u.y;
  const Vec3f local{sin_theta * std::cos(phi), sin_theta * std::sin(phi), cos_theta};
  const float pdf = 1.0f / (2.0f * kPi * (1.0f - cos_outer));
  if (!std::isfinite(pdf)) return std::nullopt;
  return LightDirection{normalize(Framef::from_normal(normalize(l.direction)).to_world(local)), pdf};
}

float LightSet::pdf_emission_direction(const LightOrigin& o, Vec3f direction) const {
  if (o.punctual == nullptr) {
    const float cos_l = dot(o.normal, direction);
    if (m_triangles[size_t(o.triangle)].double_sided) return 0.5f * std::abs(cos_l) * std::numbers::inv_pi_v<float>;
    return std::max(0.0f, cos_l) * std::numbers::inv_pi_v<float>;
  }
  const PunctualLight& l = *o.punctual;
  if (l.type == PunctualLight::Type::Point) return 0.25f * std::numbers::inv_pi_v<float>;
  const float cos_outer = std::cos(std::min(l.outer_cone_rad, kPi));
  if (dot(normalize(l.direction), direction) < cos_outer) return 0.0f;
  return 1.0f / (2.0f * kPi * (1.0f - cos_outer));
}

std::optional<LightOrigin> LightSet::origin_at_hit(uint32_t instance, uint32_t triangle, Vec3f p) const {
  if (instance >= m_first_triangle_of_instance.size() || m_first_triangle_of_instance[instance] < 0) return std::nullopt;
  const size_t index = size_t(m_first_triangle_of_instance[instance]) + triangle;
  const EmissiveTriangle& tri = m_triangles[index];
  LightOrigin o;
  o.position = p;
  o.normal = tri.normal;
  o.pdf = tri.selection * tri.inv_area;
  o.triangle = int(index);
  return o;
}

float LightSet::pdf_environment_direction(Vec3f toward_light) const {
  if (!m_has_environment) return 0.0f;
  if (!m_env_texture) return m_environment_probability / (4.0f * kPi);
  const Vec2f uv = latlong_from_direction(toward_light);
  const float sin_theta = std::sin(kPi * uv.y);
  if (sin_theta <= 0) return 0.0f;
  return m_environment_probability *
         float(m_env_distribution.pdf({uv.x, uv.y}) / (2.0 * std::numbers::pi * std::numbers::pi * double(sin_theta)));
}

float LightSet::pdf_distant_position() const { return 1.0f / (kPi * m_scene_radius * m_scene_radius); }

}  // namespace lr
