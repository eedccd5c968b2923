// Manifold joins of bidirectional path tracing (docs/light-transport.md, "Manifold joins"):
// the highlights a mirror or smooth glass shows of a small lamp, camera -> x (a delta
// reflection, or two refractions into and out of glass) -> y (an area light), which no join
// of light tracing or BDPT can make (both of the path's joins would be at a delta lobe); the
// and the caustics those objects throw onto diffuse surfaces (below). (The lamp seen directly
// is bdpt's own s = 1, t = 1 join, render/bdpt.h.)
//
// The strategy: take the light subpath's y, draw a front-plane point p of the lens, find the
// reflection point x on each specular object (or the two points where the light enters and
// leaves a glass one) by Newton's method (render/manifold.h), and join p through the lens to
// the film (the thin lens: p on its disk; the pinhole: p the pinhole, docs/light-transport.md,
// "Every camera"). The path's contribution per unit area of y and of p is
//   L_e(y -> x) R(x) T cos θ_p D,   D = dω_p / dA_y  (the generalised geometry term),
// so the estimate is that over pdf_y pdf_p, splatted where the lens puts the ray.
//
// The camera subpath makes the same path (s = 0) with density p_camera(ray) P_R (P_R: the
// probability of picking x's delta lobes) per unit cos θ_p dA_p dω_p, i.e.
// p_camera cos θ_p D P_R per unit dA_p dA_y. The two are weighted by the power heuristic.
// The seed of x depends on y and the object only (not on p), and p is drawn for the seed,
// so the manifold strategy's density of a camera path is known: the camera's side re-runs
// the solver from the same seed and counts the strategy only if it finds the same x. So the
// estimate is unbiased whatever the solver misses (there it is the camera's alone).
#pragma once
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "camera/camera_importance.h"
#include "render/film_splat.h"
#include "render/lights.h"
#include "render/manifold.h"
#include "render/materials.h"
#include "scene/accel.h"

namespace lr {

class ManifoldJoins {
 public:
  // The mesh placements whose material has a smooth (delta) reflection, with a bounding sphere
  // each. eye: the camera's position (world), which aims the seeds.
  // film_pixels: the image's width times height (the highlights join's rates).
  ManifoldJoins(const Accel& accel, const MaterialTable& materials, const LightSet& lights,
                const CameraImportance& camera, Vec3f eye, int64_t film_pixels);
  bool empty() const { return m_objects.empty(); }

  // A chain is one reflection on a specular object, or two refractions through a volume of
  // smooth glass (in and out), or (the highlights only) a reflection on one object and then
  // on another: the lamp seen in one sphere by way of another, a path that the camera finds
  // only by hitting the lamp (camera -> A -> B -> y), or into a glass volume, once or twice
  // reflected inside it, and out (camera -> in -> inside ... -> out -> y: the lamp's small
  // images inside a glass sphere, which the camera finds only by hitting the lamp too).
  // Seeds (from an eye point: the camera's position, or the diffuse vertex z): the
  // reflection's as the header says, the refractions' where the straight line from the eye
  // to y enters and leaves the object, the two reflections' on B as for a reflection from A's
  // centre, then on A as for a reflection toward B's seed, the internal reflections' the
  // paths of an ideal sphere (internal_seeds).
  enum class Chain : uint8_t { Reflection, Refraction, TwoReflections, InternalReflection, TwoInternalReflections };
  static constexpr int kMaxChainVertices = 4;
  // The vertices of a chain of this kind.
  static int vertices_of(Chain kind);
  // The kind of chain that a camera path's delta vertices make, where they go on to
  // `after_last` (unit normals: their surfaces' geometric ones, as the path met them; the
  // placements of their meshes): one reflection, two refractions on one placement, two
  // reflections on two, or two refractions on one placement with one or two reflections
  // between them on it. nullopt for any other run of one to four delta vertices.
  static std::optional<Chain> chain_of(std::span<const Vec3f> x, std::span<const Vec3f> normals,
                                       std::span<const uint32_t> instances, Vec3f after_last);

  // Highlights: light point y (an area light's origin, as the light subpath drew it) joined to
  // the front-plane point drawn for u, through one specular object's chain (one reflection,
  // or into and out of a glass volume) or two objects' reflections (seeded from the camera's
  // position), drawn by u.x with probability P_c (highlight_chain_weight; u.x then rescaled
  // for the front-plane point).
  // Splats as the t = 1 joins do (film value times pixel area), divided by P_c and weighted
  // against the camera's s = 0. Only chains whose path (their vertices and y) has at most
  // max_depth vertices.
  // In two steps, so that the joins of many light subpaths go through the lens together
  // (CameraImportance::connect_batch): draw_highlight finds the chain and its front-plane
  // point, and asks the camera for `request`; splat_highlight splats with the answer.
  struct HighlightJoin {
    CameraImportance::JoinRequest request;  // connect_through's form: the chain's first vertex x
    Rgb radiance;                           // the lamp's radiance times the chain's throughput
    double d = 0, p_lobes = 0;              // the chain's Caustic::d and p_lobes
    double r2 = 0;                          // |x - front-plane point|^2
    double p_manifold = 0;                  // the density of the draw per unit area of y: pdf_y P_c
  };
  // Drawn for a light path from y's emissive triangle with probability highlight_rate(y) (by
  // u.x, rescaled); the estimate divides by it.
  std::optional<HighlightJoin> draw_highlight(const LightOrigin& y, Vec2d u, double wavelength_nm, int max_depth) const;
  // The rate of the highlights join for light points of y's emissive triangle, set by the
  // constructor's pilot (set_highlight_rates): one join per light path would put thousands
  // of splats into each pixel of a large lamp's small reflections, where the camera's paths
  // put a few samples; the rate keeps about kHighlightSplatsPerSample splats per camera sample
  // in the pixels its joins reach (1 where the pilot cannot tell how many they are). Any rate
  // keeps the estimate unbiased: it divides the join's estimate and multiplies its density
  // in the camera's weight.
  double highlight_rate(const LightOrigin& y) const;
  static void splat_highlight(const HighlightJoin& join, const std::optional<CameraConnection>& connection,
                              std::vector<FilmSplat>* splats);

  // The power-heuristic weight of the camera subpath's s = 0 strategy for the path camera
  // point z0 -> x (a chain of this kind, x[i] on mesh placement instances[i], x[0] next to
  // z0) -> y (an area light's point, origin_at_hit's); 1 where the highlights do not make
  // that path.
  double camera_weight(Vec3f z0, Chain kind, std::span<const uint32_t> instances, std::span<const Vec3f> x,
                       const LightOrigin& y, double wavelength_nm) const;

  // ---- Caustics at a diffuse vertex: z -> specular chain -> y (seeded with z for the eye) ----

  // The caustic join at camera-subpath vertex z (arriving from w_camera, its BSDF prepared
  // for it, its throughput beta) for light point y (the s = 1 strategy's, an area light's):
  // one object and chain kind c, drawn by u_chain with probability P_c (chain_weight: in
  // proportion to the object's solid angle from z, zero where no chain of that kind can
  // exist), solved with at most max_chain vertices; the path's contribution
  //   beta f_z |cos θ_z| Π V_i T_abs L_e D_z / (pdf_y P_c),   D_z = dω_z / dA_y,
  // times its share α. α = p_M^2 / (p_M^2 + p_0^2), the power heuristic between this
  // strategy (p_M = pdf_y P_c per unit area of y) and the camera subpath's s = 0 (p_0 =
  // pdf_z(ω_1) D_z Π P_i, P_i the camera's probabilities of picking the chain's delta lobes),
  // which keeps 1 - α (caustic_share). bdpt calls it only where the camera sees z through
  // delta vertices alone, where s = 0 is the only other strategy that makes such a path
  // (bdpt.cpp, seen_through_delta_only). Only where z reflects toward the chain, in air.
  // One solve per vertex where solving every object's chains cost bdpt x2.8 per sample on
  // the Cornell box.
  Rgb join_caustics(const SurfaceInteraction& z, Vec3f w_camera, const Framef& frame, const BsdfAtWo& at, Rgb beta,
                    const LightOrigin& y, int max_chain, float u_chain) const;
  // α of the path z -> x (kind, on mesh placement `instance`, x[0] next to z) -> y, where z
  // scatters toward w_camera (unit, its neighbour on the camera's side) with density pdf_z of
  // the direction toward x[0]; 0 where the caustic joins do not make that path (their solver
  // finds another chain, or none). z_in_medium: the segment from z to x[0] is inside a medium.
  double caustic_share(const SurfaceInteraction& z, bool z_in_medium, Vec3f w_camera, double pdf_z,
                       const LightOrigin& y, uint32_t instance, Chain kind, std::span<const Vec3f> x) const;

 private:
  struct SpecularObject {
    uint32_t instance;
    Vec3d centre;
    double radius;
    bool refracts = false;  // smooth glass bounding a volume
    float ior = 1;
    // The sum of pair_weight(A, this) over the other objects A: what the highlights' pairs
    // ending on this object weigh, but for its solid angle from the light point.
    double pairs_reaching = 0;
    struct Seed {
      uint32_t triangle = 0;
      double u = 0, v = 0;
    };
    std::array<Seed, 16 * 32> seeds;  // reflection seeds per direction bin (manifold_joins.cpp)
  };
  struct Caustic {
    ChainVertex chain[kMaxChainVertices];
    int vertices = 0;
    Vec3f w_first;       // unit, from z toward the chain's first vertex
    double d = 0;        // dω_z / dA_y
    double p_lobes = 0;  // Π P_i
    Rgb throughput;      // Π V_i, times the absorption inside the glass
    Rgb le;              // L_e from y toward the chain's last vertex
  };
  // The seed of the chain of this kind from the eye (a point; eye_normal: its surface's
  // normal, or any direction away from it) to y on the object (TwoReflections: on `object`,
  // then on `second`); nullopt where there is none.
  std::optional<Caustic> seed_chain(Vec3f eye, Vec3f eye_normal, const LightOrigin& y, const SpecularObject& object,
                                    Chain kind, const SpecularObject* second = nullptr) const;
  // The seeded chain c solved from start to y, on the side of start that *w_camera (unit,
  // toward a surface start's neighbour on the camera's side; null for the lens) is on, every
  // segment unoccluded, and its terms. False where there is none.
  bool finish_chain(Vec3f start, Vec3f start_normal, const Vec3f* w_camera, const LightOrigin& y, Caustic& c) const;
  // Both, from surface vertex z.
  std::optional<Caustic> trace_caustic(const SurfaceInteraction& z, Vec3f w_camera, const LightOrigin& y,
                                       const SpecularObject& object, Chain kind) const;
  const SpecularObject* object_of(uint32_t instance) const;
  // The weight with which the caustic join at z (camera side: the side of w_camera) toward
  // light point y picks this object's chain of this kind (join_caustics): the object's solid
  // angle from z, a quarter of it for a glass object's reflection and three quarters for
  // its refraction; 0 where the object lies wholly behind z's surface, or, for a refraction,
  // where the seed line from z to y misses it (seed_chain refuses it).
  double chain_weight(const SurfaceInteraction& z, Vec3f w_camera, const LightOrigin& y, const SpecularObject& object,
                      Chain kind) const;
  // P_c of (object, kind) at z for y: its weight over all weights (0 without any).
  double chain_probability(const SurfaceInteraction& z, Vec3f w_camera, const LightOrigin& y,
                           const SpecularObject& object, Chain kind) const;
  // One (object, kind) drawn by u in [0, 1) in proportion to weight(object, kind): the first
  // whose running sum of weights passes u times their total (one of weight 0 never does), its
  // probability, and where u fell in its share, rescaled to [0, 1) (uniform again). No object
  // where every weight is 0. Defined and used in manifold_joins.cpp.
  struct ChainPick {
    const SpecularObject* object = nullptr;
    const SpecularObject* second = nullptr;  // TwoReflections: the object reflecting toward the light
    Chain kind = Chain::Reflection;
    double probability = 0;
    double u_rescaled = 0;
  };
  // total_of_others: the weight of chains beyond the single ones (the highlights' pairs),
  // drawn after them: where u falls there, the pick has no object, the others' probability
  // and u rescaled within their share.
  template <class Weight>
  ChainPick pick_chain(double u, const Weight& weight, double total_of_others = 0) const;
  // The probability with which pick_chain draws (object, kind) for these weights (no others).
  template <class Weight>
  double probability_of(const SpecularObject& object, Chain kind, const Weight& weight) const;
  // The weight with which the highlights join from light point y picks this object's chain:
  // the object's solid angle from y times its solid angle from the camera (kind_share's split
  // for glass); 0 for a refraction whose seed line from the camera to y misses it.
  double highlight_chain_weight(const LightOrigin& y, const SpecularObject& object, Chain kind) const;
  // A pair's weight (TwoReflections, on a and then b) but for b's solid angle from the light
  // point: a's solid angle from the camera times b's share of the sphere of directions from
  // a's centre (the chance that a reflection off a meets b), each times its reflection's
  // share (kind_share). The pair's highlight weight is that times b's solid angle from y.
  double pair_weight(const SpecularObject& a, const SpecularObject& b) const;
  // The pairs' weights summed for y: O(objects), through pairs_reaching.
  double pairs_total(const LightOrigin& y) const;
  // The highlights' draw among the single chains and the pairs (a pair: b, then a given b).
  ChainPick pick_highlight_chain(double u, const LightOrigin& y) const;
  // P_c of (object, second, kind) for y: its weight over all weights (0 without any).
  double highlight_chain_probability(const LightOrigin& y, const SpecularObject& object, const SpecularObject* second,
                                     Chain kind) const;
  std::optional<ChainVertex> reflection_seed(const SpecularObject& object, Vec3d eye, Vec3d y) const;
  // Where the object's surface lies along unit direction from its centre: the hit of a ray
  // from just outside its bounding sphere inward (nullopt where it meets something else first).
  std::optional<Hit> surface_along(const SpecularObject& object, Vec3d direction) const;
  // The constructor's pilot of the highlights join: m_highlight_rate.
  void set_highlight_rates(int64_t film_pixels);
  // The seeds of an internal-reflection kind from the eye to y: the paths that the object's
  // bounding sphere, of the object's index, has from the eye into it, `reflections` times
  // around inside and out to y. They lie in the plane of the eye, y and the centre (every
  // chord of a sphere meets it at the refraction angle, so the entry point fixes the path):
  // the roots over the entry point of the exit ray's miss of y, in order of the entry angle,
  // as points on the ideal sphere.
  struct InternalSeeds {
    std::array<std::array<Vec3d, kMaxChainVertices>, 4> points;
    int count = 0, vertices = 0;
  };
  InternalSeeds internal_seeds(const SpecularObject& object, Vec3d eye, Vec3d y, int reflections) const;
  // Seed `index` put on the mesh, where its points' directions from the centre meet it.
  std::optional<Caustic> place_internal_seed(const SpecularObject& object, const InternalSeeds& seeds, int index) const;
  // The seed whose entry point lies nearest to x0. A chain solved from seed r counts only
  // where r is the nearest seed to its entry point: the seeds partition the chains, so each
  // chain has one seed that can make it (drawn with probability 1 / count), and neither side
  // needs to solve from the other seeds to know its density.
  static int nearest_internal_seed(const InternalSeeds& seeds, Vec3d x0);

  const Accel& m_accel;
  const MaterialTable& m_materials;
  const LightSet& m_lights;
  const CameraImportance& m_camera;
  Vec3d m_eye;
  std::vector<SpecularObject> m_objects;
  std::vector<float> m_highlight_rate;  // per emissive triangle (LightSet::emissive_triangles)
};

}  // namespace lr
