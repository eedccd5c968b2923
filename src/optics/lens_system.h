// A lens system as Kolb et al. 1995 trace it: surfaces (spheres, conics, even aspheres:
// surface.h) with finite clear apertures and an aperture stop, film at z = 0, optical axis +z toward the scene, rear vertex at
// z = film distance (../shared/DESIGN.md §4). Millimetres, double precision.
// A surface with file radius R (> 0: centre toward the film) and vertex at z_v has its
// centre of curvature at z = z_v - R in this frame (pbrt-v4 uses the mirrored frame, z
// negative toward the scene, hence its z_v + R). Its sag toward the film at height h is
// R - sign(R) sqrt(R^2 - h^2). The stop is a disc at its vertex with the current diameter.
#pragma once
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "core/vec.h"
#include "optics/coating.h"
#include "optics/glass.h"
#include "optics/index_table.h"
#include "optics/iris.h"
#include "optics/prescription.h"
#include "optics/surface.h"

namespace lr {

struct LensRay {
  Vec3d origin;     // mm, lens frame
  Vec3d direction;  // unit length
};

enum class RayFate : unsigned char {
  Passed,                   // left the last surface
  MissedSurface,            // no intersection with a surface
  BlockedByRim,             // hit a surface outside its clear aperture (vignetting)
  BlockedByStop,            // outside the stop's opening (its current diameter, or the iris)
  TotalInternalReflection,  // Snell has no solution (with reflections on: only past the reflection limit)
  LeftBackward,             // reflected back out of the side it entered (absorbed: film or scene side)
};
const char* to_string(RayFate fate);

struct TraceOutcome {
  RayFate fate = RayFate::Passed;
  int surface = -1;  // index (file order) of the surface where the ray died; -1 if it passed
  double transmission = 1.0;  // the iris's mask where the ray crossed the stop (1 without a mask)
  bool passed() const { return fate == RayFate::Passed; }
};

// One surface hit, for ray dumps and drawings.
struct LensHit {
  int surface;   // file order index
  Vec3d point;   // mm, lens frame (for a miss: the ray origin at that step)
  RayFate fate;  // Passed if the ray went on from here
};

// Reflections inside the lens (issue 26, docs/lens-flare.md). Off (max_reflections = 0) the
// tracers are the sequential ones, unchanged. On, every crossing of a surface between two
// media reflects or refracts, chosen with the surface's reflectance R (optics/coating.h:
// Fresnel or the coating's thin-film R at the ray's wavelength and angle; total internal
// reflection is R = 1), so the ray's weight is unchanged: an unbiased estimate of the light
// of every path with at most max_reflections reflections. Once a ray has made
// max_reflections, it refracts at each further surface with weight T = 1 - R (the paths
// with more reflections are left out, and TIR then kills it). A ray that leaves the lens on
// the side it entered is absorbed (RayFate::LeftBackward), as is one that hits a rim or the
// barrel (a missed surface).
// The film plane: the sensor (with its cover glass) records 1 - sensor_reflectance of the
// irradiance reaching it and reflects the rest specularly back into the lens (a plane
// mirror at z = 0 of unlimited extent), counted as one reflection.
struct LensReflections {
  int max_reflections = 0;
  double sensor_reflectance = 0;
  // For every air-glass surface without a coating of its own; nullopt: bare glass.
  std::optional<Coating> default_coating = std::nullopt;
};

// The reflect-or-refract choices of one ray: uniforms from a counter-based stream keyed on
// the ray's sample (so a ray is traced the same way by every tracer and thread).
struct ReflectionStream {
  uint64_t key = 0;
  uint32_t drawn = 0;
  double next_uniform();
};

// The internal path of one ray through a reflecting lens, for bidirectional path tracing's
// densities (render/bdpt.h): the surfaces it reflected at in trace order (the film plane as
// index surfaces().size(); total internal reflections included), and the probability with
// which the drawn choices made that path: the product over its crossings of R where it
// reflected and 1 - R where it refracted, while under the reflection limit (past it the
// choices are not drawn, probability 1; a total internal reflection has probability 1).
struct LensPath {
  // The most reflections a ray may make (LensSystem::set_reflections refuses more).
  static constexpr int kCapacity = 16;
  std::array<int, kCapacity> reflected_at{};
  int count = 0;
  double choice_probability = 1;
  // The same surfaces in the order a ray traced from the other end meets them (its
  // probability reset to 1: the other direction draws its own).
  LensPath reversed() const;
};

// What a trace with reflections adds to TraceOutcome: transmission then holds the weight the
// ray leaves the lens with (Passed or LeftBackward; 0 otherwise): the iris mask at every stop
// crossing, 1 - R past the limit, the sensor's 1 - R; and reflections, how many it made.
struct ReflectingTraceOutcome {
  TraceOutcome trace;
  int reflections = 0;
  // Where the first two reflections happened in the order made (surface index; the number
  // of surfaces for the film plane), -1 for none: which ghost a ray belongs to.
  std::array<int, 2> reflected_at{-1, -1};
  bool passed() const { return trace.passed(); }
};

// Up to kCapacity rays in structure-of-arrays form for trace_from_film_batch: the same
// arithmetic for every ray, surface after surface, so the compiler vectorises across rays
// (AVX-512 / AVX2 where the CPU has them). Fill origin, direction and count (and, with
// `spectral`, each ray's wavelength); the trace writes fate, surface and transmission (as
// TraceOutcome) and, for rays that passed, the ray leaving the front element in place of
// the input.
struct LensRayBatch {
  static constexpr int kCapacity = 64;
  int count = 0;
  // Each ray is traced at its own wavelength_nm (in [380, 780]) through a dispersive lens;
  // otherwise (or when the lens does not disperse) every ray sees the d-line indices.
  bool spectral = false;
  alignas(64) double wavelength_nm[kCapacity];
  alignas(64) double ox[kCapacity], oy[kCapacity], oz[kCapacity];
  alignas(64) double dx[kCapacity], dy[kCapacity], dz[kCapacity];
  alignas(64) RayFate fate[kCapacity];
  alignas(64) int surface[kCapacity];  // where the ray died; -1 if it passed
  alignas(64) double transmission[kCapacity];  // as TraceOutcome::transmission
  // With lens reflections on: each ray's ReflectionStream key (in), and how many
  // reflections it made (out).
  alignas(64) uint64_t reflection_key[kCapacity];
  alignas(64) int reflections[kCapacity];
  void set(int i, const LensRay& r) {
    ox[i] = r.origin.x, oy[i] = r.origin.y, oz[i] = r.origin.z;
    dx[i] = r.direction.x, dy[i] = r.direction.y, dz[i] = r.direction.z;
  }
  LensRay ray(int i) const { return {{ox[i], oy[i], oz[i]}, {dx[i], dy[i], dz[i]}}; }
};

class LensSystem {
 public:
  struct Surface {
    double vertex_z_mm;         // axial position, film at 0
    double radius_mm;           // paraxial radius 1 / (c + 2 A2), signed as in the file; 0 = flat (paraxial data read it)
    SurfaceShape shape;         // the exact surface (intersection, normal, sag)
    double ior_behind;          // medium on the film side of this surface
    double ior_in_front;        // medium on the scene side (1 for the front surface)
    double aperture_radius_mm;  // clear semi-aperture (for the stop: the current stop radius)
    bool is_stop;
    int medium_behind = 0;      // index into media(); ior_behind is its d-line index
    Coating coating = {};       // what it reflects with reflections on (bare: Fresnel)
    bool coating_from_scene_side = true;  // the layers are listed from the scene side (else from the film side: its air)
  };

  // Throws InputError if stop_diameter_mm exceeds the file's maximum (naming it) or is <= 0.
  LensSystem(LensPrescription prescription, double film_distance_mm,
             std::optional<double> stop_diameter_mm = std::nullopt);

  const LensPrescription& prescription() const { return m_prescription; }
  std::span<const Surface> surfaces() const { return m_surfaces; }  // file order, front to back
  int stop_index() const { return m_prescription.stop_index; }

  double film_distance_mm() const { return m_film_distance_mm; }
  void set_film_distance_mm(double film_distance_mm);
  double stop_diameter_mm() const;
  double max_stop_diameter_mm() const;
  void set_stop_diameter_mm(double diameter_mm);  // throws InputError as the constructor

  // The stop's shape and transmission (optics/iris.h): the circle by default. With blades the
  // stop diameter is the iris's equivalent diameter (same area); the blades sit in the
  // fully open stop's disk. Throws InputError as validate_iris_shape.
  void set_iris(const IrisShape& shape, std::shared_ptr<const TransmissionMask> mask = nullptr);
  const IrisShape& iris_shape() const { return m_iris_shape; }
  // nullptr for the plain circular stop (no blades, no mask): then the tracers test the
  // stop exactly as before the iris existed.
  const Iris* iris() const { return m_iris ? &*m_iris : nullptr; }

  double total_track_mm() const { return m_total_track_mm; }  // front vertex to rear vertex
  double rear_z_mm() const { return m_film_distance_mm; }
  double front_z_mm() const { return m_film_distance_mm + m_total_track_mm; }
  double rear_aperture_radius_mm() const { return m_surfaces.back().aperture_radius_mm; }

  // The distinct media behind the surfaces (media()[0] is air), each with its n(λ): a
  // catalogue glass, the nd/Vd model on rows with an Abbe number, else the constant nd
  // (optics/glass.h, lenses/FORMAT.md "Dispersion").
  std::span<const Medium> media() const { return m_media; }
  bool is_dispersive() const { return m_dispersive; }
  // Index of the medium behind surface i at a wavelength, by the exact formula.
  double index_behind(int surface, double wavelength_nm) const;
  // A copy whose media have their index at wavelength_nm at every wavelength (no
  // dispersion): paraxial data, focus and drawings at one wavelength, and `--dispersion
  // off` (at the d line every index is the file's, bit for bit).
  LensSystem at_wavelength(double wavelength_nm) const;

  // Film -> scene: through the surfaces back to front. On success *out is the ray leaving
  // the front element. `path`, when given, receives every surface hit in order. A
  // dispersive lens is traced at wavelength_nm with the exact n(λ) of each medium.
  TraceOutcome trace_from_film(const LensRay& in, LensRay* out, std::vector<LensHit>* path = nullptr,
                               double wavelength_nm = kWavelengthD_nm) const;
  // Scene -> film: front to back; *out leaves the rear element toward the film.
  TraceOutcome trace_from_scene(const LensRay& in, LensRay* out, std::vector<LensHit>* path = nullptr,
                                double wavelength_nm = kWavelengthD_nm) const;
  // Reflections (see LensReflections); the default coating replaces the previous default on
  // the surfaces without their own. Throws InputError for a negative count or a sensor
  // reflectance outside [0, 1].
  void set_reflections(const LensReflections& reflections);
  const LensReflections& reflections() const { return m_reflections; }
  bool reflects() const { return m_reflections.max_reflections > 0; }
  // A copy without reflections: what pupil tables and bounds are built from (they bound the
  // sequential rays).
  LensSystem sequential() const;
  // Surface i's reflectance for a ray arriving from the scene side (toward_film) or the
  // film side at cosine cos_incident > 0 with its normal, at wavelength_nm; 1 past the
  // critical angle; 0 where the index does not change.
  double surface_reflectance_at(int surface, bool toward_film, double cos_incident, double wavelength_nm) const;

  // With reflections on: the traces with the reflect-or-refract choices drawn from `stream`
  // (the film -> scene trace includes the sensor's 1 - R in the weight). `path` gets every
  // hit, the reflections included (a reflection is a hit whose next hit is on the same side).
  // lens_path, when given, receives the internal path the ray took (at most
  // LensPath::kCapacity reflections: max_reflections must not exceed it).
  ReflectingTraceOutcome trace_from_film_reflecting(const LensRay& in, ReflectionStream& stream, LensRay* out,
                                                    std::vector<LensHit>* path = nullptr,
                                                    double wavelength_nm = kWavelengthD_nm,
                                                    LensPath* lens_path = nullptr) const;
  ReflectingTraceOutcome trace_from_scene_reflecting(const LensRay& in, ReflectionStream& stream, LensRay* out,
                                                     std::vector<LensHit>* path = nullptr,
                                                     double wavelength_nm = kWavelengthD_nm,
                                                     LensPath* lens_path = nullptr) const;
  // Ray `in` traced along a given internal path (reflecting where lens_path says, refracting
  // elsewhere, with trace_from_*_reflecting's weights), and in *choice_probability the
  // probability that trace_from_*_reflecting's drawn choices take that path from `in` (0
  // where the ray cannot follow it: it dies, meets total internal reflection where the path
  // refracts, or leaves with fewer reflections). The densities of one path seen from both
  // ends of the lens (camera/camera_importance.h).
  ReflectingTraceOutcome trace_from_film_replaying(const LensRay& in, const LensPath& lens_path, LensRay* out,
                                                   double wavelength_nm, double* choice_probability) const;
  ReflectingTraceOutcome trace_from_scene_replaying(const LensRay& in, const LensPath& lens_path, LensRay* out,
                                                    double wavelength_nm, double* choice_probability) const;

  // One ghost path, for ghost pictures and drawings (lens_tools/ghosts.h): the ray reflects
  // at surface reflect_at[0], then at reflect_at[1] (in trace order; index size() is the
  // film plane), and refracts at every other crossing, whatever max_reflections is. The
  // weight is the path's exact share of the ray's power: R at the two reflections, 1 - R at
  // every other crossing of a surface between two media (the iris mask included). Total
  // internal reflection where the path refracts ends it.
  ReflectingTraceOutcome trace_from_film_along(const LensRay& in, std::array<int, 2> reflect_at, LensRay* out,
                                               std::vector<LensHit>* path = nullptr,
                                               double wavelength_nm = kWavelengthD_nm) const;
  ReflectingTraceOutcome trace_from_scene_along(const LensRay& in, std::array<int, 2> reflect_at, LensRay* out,
                                                std::vector<LensHit>* path = nullptr,
                                                double wavelength_nm = kWavelengthD_nm) const;
  // Every path inside the lens with two reflections, as trace_from_scene_along takes them
  // (reflecting at [0], then at [1] < [0]; the film plane, index surfaces().size(), with a
  // sensor reflectance): the ghosts a join traces all of (camera/camera_importance.h).
  std::vector<std::array<int, 2>> two_reflection_paths_from_scene() const;
  // trace_from_scene_along ({-1, -1}: the sequential path), and in *film_probability the
  // probability that a ray traced back from the film along the same path makes its choices
  // (trace_from_film_reflecting's draws under the reflection limit): what bdpt weighs a
  // join that traces every ghost against the camera's rays.
  ReflectingTraceOutcome trace_ghost_from_scene(const LensRay& in, std::array<int, 2> reflect_at, LensRay* out,
                                                double wavelength_nm, double* film_probability) const;

  // trace_from_film for batch.count rays at once (same fates; results equal to rounding,
  // since the vector code may contract multiply-adds; a spectral batch takes each ray's
  // indices from IndexTable, within 1e-8 of the exact n(λ)). With reflections on, the
  // rays are traced as trace_from_film_reflecting with the streams of batch.reflection_key:
  // in the vector code up to the first reflection each one draws, and from there alone.
  void trace_from_film_batch(LensRayBatch& batch) const;
  // trace_from_scene for batch.count rays at once, the mirror image of trace_from_film_batch
  // (the sequential trace, whatever the reflections; same fates and results to rounding):
  // for rays drawn by the thousand, such as the entrance-pupil bounds' trials. A lens with
  // an even asphere is traced ray by ray.
  void trace_from_scene_batch(LensRayBatch& batch) const;

 private:
  // Per-surface constants of the tracer, kept in file order (see lens_system.cpp).
  struct TraceSurface {
    double vertex_z_mm;
    SurfaceShape shape;
    double aperture_radius2_mm2; // squared clear semi-aperture (current stop radius on the stop)
    double eta_from_film;        // n_behind / n_in_front (Snell's n1 / n2 going toward the scene)
    double eta_from_scene;       // n_in_front / n_behind
    bool refracts;               // the index changes across the surface (at some wavelength)
    RayFate block_fate;          // BlockedByStop on the stop, BlockedByRim elsewhere
    int medium_behind, medium_in_front;  // indices into m_media
    bool iris;                   // the stop with an iris: its test follows the rim test
  };
  // A ray's crossing of surface i (steps 1 and 2 of lens_system.cpp): the point, its
  // vertex-relative height, the even asphere's gradient for the normal, the iris mask's
  // transmission there; fate Passed when the ray goes on.
  struct SurfaceArrival {
    Vec3d p;
    double pz = 0;
    double radial = 0, axial = 1;
    double mask = 1;
    RayFate fate = RayFate::Passed;
  };
  template <bool TowardScene>
  SurfaceArrival arrive(int i, const Vec3d& o, const Vec3d& d, std::vector<LensHit>* path) const;
  Vec3d normal_at(int i, const SurfaceArrival& a) const;  // unit, facing +z
  // n_from / n_to for a ray crossing surface i (at the d line unless per_ray_index).
  double eta_at(int i, bool toward_scene, bool per_ray_index, double wavelength_nm) const;
  template <bool FromFilm>
  TraceOutcome trace(const LensRay& in, LensRay* out, std::vector<LensHit>* path, double wavelength_nm) const;
  // A ray inside the lens with reflections on, about to meet surface `next` (or the film
  // plane, next == size, or to leave the front, next == -1).
  struct ReflectingRay {
    Vec3d o, d;
    int next;
    bool toward_scene;
    int reflections = 0;
    double weight = 1;
    std::array<int, 2> reflected_at{-1, -1};
  };
  // Choices: how each crossing picks reflect or refract (lens_system.cpp: drawn from a
  // stream, or prescribed for one ghost path).
  template <class Choices>
  ReflectingTraceOutcome trace_reflecting(ReflectingRay ray, bool from_film, Choices& choices, LensRay* out,
                                          std::vector<LensHit>* path, double wavelength_nm) const;
  void finish_batch_reflections(LensRayBatch& batch, const double* record) const;
  void update_coatings();
  void update_geometry();
  void update_iris();
  void apply_iris_batch(LensRayBatch& batch, int* code) const;
  int add_medium(const Medium& medium);  // index of an equal medium, or of the one appended
  void build_index_tables();
  // The indices of medium m at a batch's located wavelengths.
  void medium_indices(int medium, const IndexTable::Positions& positions, double* n) const;

  LensPrescription m_prescription;
  std::vector<Surface> m_surfaces;
  std::vector<TraceSurface> m_trace;
  std::vector<Medium> m_media;
  bool m_dispersive = false;
  // Per medium, for spectral batches (shared by copies: they are large and never change).
  std::shared_ptr<const std::vector<IndexTable>> m_index_tables;
  double m_film_distance_mm;
  double m_total_track_mm;
  IrisShape m_iris_shape;
  std::shared_ptr<const TransmissionMask> m_mask;
  std::optional<Iris> m_iris;  // with blades or a mask
  LensReflections m_reflections;
};

}  // namespace lr
