// Light sampling for next-event estimation:
//  - emissive triangles, chosen in proportion to power (luminance of the emitted radiance x
//    area x pi, twice for double-sided emitters), a uniform point by area, the density
//    converted to solid angle: pdf_omega = pdf_area d^2 / |cos theta_light|;
//  - KHR_lights_punctual point, spot and directional lights (delta distributions);
//  - the environment: a constant one by cosine-weighted directions around the shading
//    normal, a lat-long image importance-sampled by luminance x sin(theta).
// The environment's power compared with local lights depends on the scene's extent and is
// not meaningful, so when both exist it gets a fixed half of the light samples.
#pragma once
#include <cmath>
#include <cstdint>
#include <optional>
#include <vector>

#include "core/sampling.h"
#include "core/vec.h"
#include "render/materials.h"
#include "scene/scene.h"

namespace lr {

struct LightSample {
  // Area / environment: incident radiance along wi. Delta lights: the incident irradiance
  // on a surface facing the light (already divided by d^2 and attenuated).
  Rgb li;
  Vec3f wi;               // unit, toward the light
  float distance = 0;     // to the sampled point; infinite for environment and directional
  float pdf = 0;          // solid angle, selection included; delta lights: the selection probability
  bool delta = false;
};

// An emissive triangle in world space.
struct EmissiveTriangle {
  Vec3f p0, e1, e2;    // p = p0 + b1 e1 + b2 e2
  Vec3f normal;        // unit, the front side (winding order, mirrored transforms accounted for)
  float area = 0;
  float inv_area = 0;  // 1 / area (0 for a zero-area triangle)
  float selection = 0; // probability that sample() picks this triangle (environment share included)
  int material = -1;
  bool double_sided = false;
  bool textured = false;  // emission varies over the triangle (an emissive texture)
  Rgb radiance;           // the emitted radiance when not textured
  Vec2f uv[2][3];      // texture coordinates of the three vertices, both sets
};

// The part of a light sample that does not depend on the shading point (LightSet::choose):
// the light that u_select picks and, for an emissive triangle, the point on it that u picks.
// The path tracer draws it with a vertex's sampler dimensions, before the vertex's hit is
// known, so that what waits on the hit is only the chain from that point to the pdf.
struct LightChoice {
  Vec3f point;          // area light: on the triangle
  float selection = 0;  // probability of the choice, environment share included; 0: no local light
  Vec2f barycentric;    // area light: (b1, b2) of the point
  const EmissiveTriangle* triangle = nullptr;  // the area light, or null
  const PunctualLight* punctual = nullptr;      // the punctual light, or null
};

// Where a light path starts (LightSet::sample_origin).
struct LightOrigin {
  Vec3f position;
  Vec3f normal;        // area light: the front side's unit normal; point and spot: zero
  float pdf = 0;       // area light: selection / area (1/m^2); point and spot: the selection probability
  int triangle = -1;   // index into emissive_triangles(), or -1
  const PunctualLight* punctual = nullptr;
  Rgb radiance;        // area light: the emitted radiance at the point (either side it emits from)
};

// A ray of light from the environment or a directional light (LightSet::sample_distant):
// it starts on a disk of the scene's bounding radius R, perpendicular to the light's
// direction, outside the scene, so every ray of that direction that meets the scene is a
// ray from the disk. beta = L (or the directional irradiance) / (pdf_direction pdf_disk),
// pdf_disk = 1 / (pi R^2), the selection included.
struct DistantLightRay {
  Vec3f origin, direction;  // direction: unit, the way the light travels
  Rgb beta;
  // Density of the direction (solid angle, the selection included; a directional light:
  // its selection probability, a delta in direction).
  float pdf_direction = 0;
  bool delta_direction = false;
};

struct LightDirection {
  Vec3f direction;  // unit, leaving the light
  float pdf = 0;    // solid angle
};

class LightSet {
 public:
  // bounds: the scene's world bounds (for a directional light's power).
  LightSet(const Scene& scene, Vec3f bounds_min, Vec3f bounds_max);

  bool empty() const { return !m_has_environment && m_selection.size() == 0; }
  bool has_environment() const { return m_has_environment; }
  // Draws a light for shading point p with shading normal n (unit). pdf == 0: no sample.
  LightSample sample(Vec3f p, Vec3f n, float u_select, Vec2f u) const;
  // The same with the shading frame (z = n) that the caller has built already.
  LightSample sample_in_frame(Vec3f p, const Framef& shading_frame, float u_select, Vec2f u) const;
  // sample_in_frame in two steps: choose() reads only the sampler's numbers,
  // sample_chosen() finishes the sample at p with the same arithmetic (the same values).
  LightChoice choose(float u_select, Vec2f u) const;
  LightSample sample_chosen(const LightChoice& choice, Vec3f p, const Framef& shading_frame, float u_select,
                            Vec2f u) const {
    if (choice.triangle) [[likely]]
      return sample_area(choice, p);
    return sample_other(choice, p, shading_frame, u_select, u);
  }

  // Emitted radiance of an emitter hit from direction `toward_viewer` (unit, from the hit
  // toward where the ray came from); zero on the back of a one-sided emitter.
  Rgb emitted_at_hit(uint32_t instance, uint32_t triangle, const Vec2f uv[2], Vec3f toward_viewer) const;
  // Solid-angle density with which sample() from `from` draws the hit emitter point `p`.
  float pdf_emitter_hit(uint32_t instance, uint32_t triangle, Vec3f from, Vec3f p) const;

  Rgb eval_environment(Vec3f direction) const;  // direction unit, world
  // Density with which sample() at a point with shading normal n draws environment direction d.
  float pdf_environment(Vec3f n, Vec3f direction) const;

  const std::vector<EmissiveTriangle>& emissive_triangles() const { return m_triangles; }

  // ---- emission, for paths that start on the lights (light tracing, render/light_tracer.h) ----
  // A point on a light for u_select (which picks_distant refused): an area, point or spot
  // light in proportion to power among the lights other than the environment. nullopt: no
  // such light.
  std::optional<LightOrigin> sample_origin(float u_select, Vec2f u_position) const;
  // Radiance (area lights; 0 behind a one-sided emitter) or intensity (point and spot
  // lights, with the spot cone and the range window at `distance`) leaving the origin along
  // the unit `direction`.
  Rgb emitted_from(const LightOrigin& origin, Vec3f direction, float distance) const;
  // Whether a light path starts on the environment or a directional light (probability
  // that of sample()'s environment share, and of the directional lights' power among the
  // others), decided by u_select as sample_origin and sample_distant read it.
  bool picks_distant(float u_select) const;
  // The ray of a distant light for u_select (which picks_distant accepted), u_direction
  // (the environment's direction, importance-sampled as sample() draws it) and u_disk.
  std::optional<DistantLightRay> sample_distant(float u_select, Vec2f u_direction, Vec2f u_disk) const;
  // A direction leaving the origin: cosine-weighted about the emitting side's normal (each
  // side of a double-sided emitter with probability 1/2), uniform over the sphere (point)
  // or over the cone of a spot light; pdf in solid angle.
  std::optional<LightDirection> sample_direction(const LightOrigin& origin, Vec2f u) const;

  // ---- densities of those samples, for bidirectional path tracing's weights (render/bdpt.h) ----
  // Solid-angle density with which sample_direction draws `direction` from the origin.
  float pdf_emission_direction(const LightOrigin& origin, Vec3f direction) const;
  // The origin sample_origin would have drawn at point p of an emitter the path hit
  // (position, normal, density, triangle; the radiance left out); nullopt for a triangle
  // that does not emit.
  std::optional<LightOrigin> origin_at_hit(uint32_t instance, uint32_t triangle, Vec3f p) const;
  // Density with which sample_distant draws the environment direction toward_light
  // (solid angle, the selection included).
  float pdf_environment_direction(Vec3f toward_light) const;
  // Density of sample_distant's disk origins, 1 / (pi R^2) (1/m^2).
  float pdf_distant_position() const;

 private:
  Rgb triangle_radiance(const EmissiveTriangle& tri, const Vec2f uv[2]) const;
  // sample_chosen's area light: inline, it is the path tracer's light sample at most vertices.
  LightSample sample_area(const LightChoice& choice, Vec3f p) const;
  // sample_chosen's environment and punctual lights (and no sample).
  LightSample sample_other(const LightChoice& choice, Vec3f p, const Framef& shading_frame, float u_select,
                           Vec2f u) const;

  const Scene& m_scene;
  std::vector<EmissiveTriangle> m_triangles;
  std::vector<int64_t> m_first_triangle_of_instance;  // -1: the instance does not emit
  std::vector<const PunctualLight*> m_punctual;
  Distribution1D m_selection;  // over emissive triangles, then punctual lights
  float m_environment_probability = 0;
  Vec3f m_scene_centre;      // of the bounding box
  float m_scene_radius = 0;  // half its diagonal
  bool m_has_environment = false;
  const Texture* m_env_texture = nullptr;
  Distribution2D m_env_distribution;
};

inline LightChoice LightSet::choose(float u_select, Vec2f u) const {
  LightChoice c;
  if (u_select < m_environment_probability || m_selection.size() == 0) return c;
  // Without an environment u_select is already the emitters' own (the same value, without
  // the division's latency on every light sample).
  const float u_local = m_environment_probability > 0
                            ? (u_select - m_environment_probability) / (1.0f - m_environment_probability)
                            : u_select;
  float pmf = 0;
  const size_t index = m_selection.sample_discrete_float(u_local, &pmf);
  const float selection = (1.0f - m_environment_probability) * pmf;
  if (!(selection > 0)) return c;
  c.selection = selection;
  if (index < m_triangles.size()) {
    const EmissiveTriangle& tri = m_triangles[index];
    c.triangle = &tri;
    c.barycentric = uniform_sample_triangle(u);
    c.point = tri.p0 + tri.e1 * c.barycentric.x + tri.e2 * c.barycentric.y;
  } else {
    c.punctual = m_punctual[index - m_triangles.size()];
  }
  return c;
}

// The solid-angle density is pdf_area d^2 / |cos theta_light| (the header's comment).
inline LightSample LightSet::sample_area(const LightChoice& c, Vec3f p) const {
  LightSample s;
  const EmissiveTriangle& tri = *c.triangle;
  const Vec3f d = c.point - p;
  const float dist2 = length_squared(d);
  if (!(dist2 > 0)) return s;
  const float dist = std::sqrt(dist2);
  s.wi = d * (1.0f / dist);
  const float cos_l = -dot(tri.normal, s.wi);
  if (!tri.double_sided && cos_l <= 0) return s;
  if (cos_l == 0) return s;
  if (tri.textured) {
    Vec2f uv[2];
    const Vec2f b = c.barycentric;
    const float b0 = 1.0f - b.x - b.y;
    for (int set = 0; set < 2; ++set) uv[set] = tri.uv[set][0] * b0 + tri.uv[set][1] * b.x + tri.uv[set][2] * b.y;
    s.li = triangle_radiance(tri, uv);
  } else {
    s.li = tri.radiance;
  }
  s.distance = dist;
  s.pdf = c.selection * dist2 * tri.inv_area / std::abs(cos_l);
  return s;
}

// Lat-long mapping of Environment: +Y up, u = 0 at -Z increasing toward +X, v = 0 at +Y.
Vec3f direction_from_latlong(Vec2f uv);
Vec2f latlong_from_direction(Vec3f direction);

}  // namespace lr
