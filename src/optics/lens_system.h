// A lens system as Kolb et al. 1995 trace it: surfaces (spheres, conics, even aspheres:
// surface.h) with finite clear apertures and an aperture stop, film at z = 0, optical axis +z toward the scene, rear vertex at
// z = film distance (../shared/DESIGN.md §4). Millimetres, double precision.
// A surface with file radius R (> 0: centre toward the film) and vertex at z_v has its
// centre of curvature at z = z_v - R in this frame (pbrt-v4 uses the mirrored frame, z
// negative toward the scene, hence its z_v + R). Its sag toward the film at height h is
// R - sign(R) sqrt(R^2 - h^2). The stop is a disc at its vertex with the current diameter.
#pragma once
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "core/vec.h"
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
  TotalInternalReflection,  // Snell has no solution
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
  // trace_from_film for batch.count rays at once (same fates; results equal to rounding,
  // since the vector code may contract multiply-adds; a spectral batch takes each ray's
  // indices from IndexTable, within 1e-8 of the exact n(λ)).
  void trace_from_film_batch(LensRayBatch& batch) const;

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
  template <bool FromFilm>
  TraceOutcome trace(const LensRay& in, LensRay* out, std::vector<LensHit>* path, double wavelength_nm) const;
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
};

}  // namespace lr
