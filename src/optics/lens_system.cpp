// Exact ray tracing through a lens system (Kolb, Mitchell, Hanrahan 1995, §3).
//
// Frame: film at z = 0, +z toward the scene, rear vertex at z = film distance. Each surface
// is traced in three steps, in both tracers:
//   1. intersection: the surface's shape (surface.h) gives the crossing and the normal;
//   2. aperture test: outside the clear aperture (the stop's current radius on the stop)
//      the ray is blocked; with an iris (optics/iris.h) the stop's radius is the opening's
//      bounding circle, and then the blades' half-planes decide and the mask weights;
//   3. refraction with the index ratio eta of the two media (at the ray's wavelength for a
//      dispersive lens: exact n(λ) in the scalar tracer, IndexTable in the batch): vector Snell's law,
//      d' = eta d + (eta cos_i - cos_t) n with n facing the incident ray;
//      sin^2_t = eta^2 (1 - cos_i^2) > 1 is total internal reflection (the ray dies).
#include "optics/lens_system.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/error.h"
#include "core/rng.h"

namespace lr {

const char* to_string(RayFate fate) {
  switch (fate) {
    case RayFate::Passed: return "passed";
    case RayFate::MissedSurface: return "missed_surface";
    case RayFate::BlockedByRim: return "blocked_by_rim";
    case RayFate::BlockedByStop: return "blocked_by_stop";
    case RayFate::TotalInternalReflection: return "total_internal_reflection";
    case RayFate::LeftBackward: return "left_backward";
  }
  return "unknown";
}

namespace {

std::string format_mm(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

void check_film_distance(double film_distance_mm) {
  if (!(film_distance_mm > 0) || !std::isfinite(film_distance_mm))
    throw InputError::for_option("--film", "the film distance (rear vertex to film) must be a positive number of mm, found " +
                                               format_mm(film_distance_mm));
}

// What the file says about the medium behind a surface (lenses/FORMAT.md "Dispersion").
Medium medium_behind(const LensSurfaceSpec& s, const std::string& path) {
  const FileLoc where{path, s.source_line, 0};
  if (s.glass) return Medium::from_glass(*s.glass, where);
  const double nd = s.ior == 0 ? 1.0 : s.ior;  // pbrt's stop rows use 0 for air
  if (s.abbe_number && nd > 1) return Medium::from_abbe(nd, *s.abbe_number, where);
  return Medium::constant(nd);
}

}  // namespace

LensSystem::LensSystem(LensPrescription prescription, double film_distance_mm, std::optional<double> stop_diameter_mm)
    : m_prescription(std::move(prescription)), m_film_distance_mm(film_distance_mm), m_total_track_mm(0) {
  LR_CHECK(!m_prescription.surfaces.empty());
  LR_CHECK(m_prescription.stop_index >= 0 && m_prescription.stop_index < int(m_prescription.surfaces.size()));
  check_film_distance(film_distance_mm);
  const auto& specs = m_prescription.surfaces;
  // The last row's thickness is the file's image distance (0 in pbrt files): not track.
  for (size_t i = 0; i + 1 < specs.size(); ++i) m_total_track_mm += specs[i].thickness_mm;
  m_media.push_back(Medium());  // air
  double n_in_front = 1;
  for (const LensSurfaceSpec& s : specs) {
    const int medium = add_medium(medium_behind(s, m_prescription.path));
    const double n_behind = m_media[size_t(medium)].nd();
    const SurfaceShape shape = surface_shape_of(s);
    const double paraxial_c = shape.paraxial_curvature_per_mm();
    m_surfaces.push_back({.vertex_z_mm = 0,
                          // Spheres keep the file's radius bit for bit (1 / (1 / R) may differ).
                          .radius_mm = s.asphere_coefficients[0] == 0 ? s.radius_mm : (paraxial_c == 0 ? 0.0 : 1.0 / paraxial_c),
                          .shape = shape,
                          .ior_behind = n_behind,
                          .ior_in_front = n_in_front,
                          .aperture_radius_mm = 0.5 * s.aperture_diameter_mm,
                          .is_stop = s.is_stop,
                          .medium_behind = medium,
                          .coating = {}});
    n_in_front = n_behind;
  }
  m_dispersive = std::any_of(m_media.begin(), m_media.end(), [](const Medium& m) { return m.dispersive(); });
  build_index_tables();
  if (stop_diameter_mm) set_stop_diameter_mm(*stop_diameter_mm);
  update_geometry();
  update_coatings();
}

int LensSystem::add_medium(const Medium& medium) {
  const auto it = std::find(m_media.begin(), m_media.end(), medium);
  if (it != m_media.end()) return int(it - m_media.begin());
  m_media.push_back(medium);
  return int(m_media.size()) - 1;
}

void LensSystem::build_index_tables() {
  if (!m_dispersive) {
    m_index_tables.reset();
    return;
  }
  auto tables = std::make_shared<std::vector<IndexTable>>();
  for (const Medium& m : m_media) tables->emplace_back(m);
  m_index_tables = std::move(tables);
}

double LensSystem::index_behind(int surface, double wavelength_nm) const {
  return m_media[size_t(m_surfaces[size_t(surface)].medium_behind)].index_at(wavelength_nm);
}

LensSystem LensSystem::at_wavelength(double wavelength_nm) const {
  LensSystem copy = *this;
  for (Medium& m : copy.m_media) m = Medium::constant(m.index_at(wavelength_nm));
  double n_in_front = 1;
  for (Surface& s : copy.m_surfaces) {
    s.ior_in_front = n_in_front;
    s.ior_behind = n_in_front = copy.m_media[size_t(s.medium_behind)].nd();
  }
  copy.m_dispersive = false;
  copy.build_index_tables();
  copy.update_geometry();
  return copy;
}

void LensSystem::update_geometry() {
  const auto& specs = m_prescription.surfaces;
  double z = m_film_distance_mm + m_total_track_mm;
  m_trace.clear();
  for (size_t i = 0; i < m_surfaces.size(); ++i) {
    Surface& s = m_surfaces[i];
    const int medium_in_front = i == 0 ? 0 : m_surfaces[i - 1].medium_behind;
    s.vertex_z_mm = z;
    z -= specs[i].thickness_mm;
    m_trace.push_back({.vertex_z_mm = s.vertex_z_mm,
                       .shape = s.shape,
                       .aperture_radius2_mm2 = s.aperture_radius_mm * s.aperture_radius_mm,
                       .eta_from_film = s.ior_behind / s.ior_in_front,
                       .eta_from_scene = s.ior_in_front / s.ior_behind,
                       .refracts = s.ior_behind != s.ior_in_front || s.medium_behind != medium_in_front,
                       .block_fate = s.is_stop ? RayFate::BlockedByStop : RayFate::BlockedByRim,
                       .medium_behind = s.medium_behind,
                       .medium_in_front = medium_in_front,
                       .iris = false});
  }
  if (m_iris) {
    // The stop's rim test becomes the opening's bounding circle; the iris test follows it.
    TraceSurface& stop = m_trace[size_t(stop_index())];
    stop.aperture_radius2_mm2 = m_iris->outer_radius_mm() * m_iris->outer_radius_mm();
    stop.iris = true;
  }
}

void LensSystem::set_iris(const IrisShape& shape, std::shared_ptr<const TransmissionMask> mask) {
  validate_iris_shape(shape);
  m_iris_shape = shape;
  m_mask = std::move(mask);
  update_iris();
}

void LensSystem::update_iris() {
  m_iris.reset();
  if (m_iris_shape.blades != 0 || m_mask)
    m_iris.emplace(m_iris_shape, stop_diameter_mm(), 0.5 * max_stop_diameter_mm(), m_mask);
  update_geometry();
}

void LensSystem::set_film_distance_mm(double film_distance_mm) {
  check_film_distance(film_distance_mm);
  m_film_distance_mm = film_distance_mm;
  update_geometry();
}

double LensSystem::stop_diameter_mm() const { return 2.0 * m_surfaces[stop_index()].aperture_radius_mm; }

double LensSystem::max_stop_diameter_mm() const { return m_prescription.surfaces[stop_index()].aperture_diameter_mm; }

void LensSystem::set_stop_diameter_mm(double diameter_mm) {
  if (!(diameter_mm > 0) || !std::isfinite(diameter_mm))
    throw InputError::for_option("--aperture", "the stop diameter must be a positive number of mm, found " + format_mm(diameter_mm));
  if (diameter_mm > max_stop_diameter_mm())
    throw InputError::for_option("--aperture", format_mm(diameter_mm) + " mm is larger than the fully open stop of " +
                                                   m_prescription.name + ", " + format_mm(max_stop_diameter_mm()) + " mm");
  m_surfaces[stop_index()].aperture_radius_mm = 0.5 * diameter_mm;
  if (!m_trace.empty()) m_trace[stop_index()].aperture_radius2_mm2 = 0.25 * diameter_mm * diameter_mm;
  if (m_iris) update_iris();
}

template <bool TowardScene>
LensSystem::SurfaceArrival LensSystem::arrive(int i, const Vec3d& o, const Vec3d& d, std::vector<LensHit>* path) const {
  const TraceSurface& s = m_trace[i];
  SurfaceArrival a;
  const double oz = o.z - s.vertex_z_mm;  // vertex-relative origin height
  // 1. Intersection.
  const SurfaceShape& shape = s.shape;
  SurfaceCrossing crossing;
  switch (shape.kind) {
    case SurfaceKind::Flat: crossing = intersect_flat(oz, d.z); break;
    case SurfaceKind::Sphere:
      crossing = sphere_near_root(shape.radius_mm, TowardScene)
                     ? intersect_sphere<true>(shape.radius_mm, o.x, o.y, oz, d.x, d.y, d.z)
                     : intersect_sphere<false>(shape.radius_mm, o.x, o.y, oz, d.x, d.y, d.z);
      break;
    case SurfaceKind::Conic:
      crossing = intersect_conic<TowardScene>(shape.curvature_per_mm, shape.conic_factor(), o.x, o.y, oz, d.x, d.y, d.z);
      break;
    case SurfaceKind::EvenAsphere: {
      const AsphereCrossing search = intersect_even_asphere<TowardScene>(shape, o.x, o.y, oz, d.x, d.y, d.z);
      if (search.result == AsphereResult::OutsideExtent) {
        // The ray passes the surface outside its clear aperture: the mount blocks it (the
        // recorded point is where it crosses the rim's plane).
        const double t_rim = (-shape.sag_at_extent_mm - oz) / d.z;
        if (path) path->push_back({i, {o.x + t_rim * d.x, o.y + t_rim * d.y, o.z + t_rim * d.z}, s.block_fate});
        a.fate = s.block_fate;
        return a;
      }
      crossing = {search.t, search.result == AsphereResult::Hit};  // no convergence: a reported miss
      a.radial = search.radial, a.axial = search.axial;
      break;
    }
  }
  if (!crossing.real) {
    if (path) path->push_back({i, o, RayFate::MissedSurface});
    a.fate = RayFate::MissedSurface;
    return a;
  }
  const double t = crossing.t;
  a.p = Vec3d{o.x + t * d.x, o.y + t * d.y, o.z + t * d.z};
  a.pz = a.p.z - s.vertex_z_mm;
  // Behind the ray, NaN (tangent), or on the far side of the surface: the cap is missed.
  if (!(t > 0) || !shape.on_vertex_side(a.pz)) {
    if (path) path->push_back({i, o, RayFate::MissedSurface});
    a.fate = RayFate::MissedSurface;
    return a;
  }
  // 2. Aperture test.
  if (a.p.x * a.p.x + a.p.y * a.p.y > s.aperture_radius2_mm2) {
    if (path) path->push_back({i, a.p, s.block_fate});
    a.fate = s.block_fate;
    return a;
  }
  // The iris (issue 11): the rim test above used its bounding circle.
  if (s.iris) {
    if (!m_iris->inside(a.p.x, a.p.y)) {
      if (path) path->push_back({i, a.p, RayFate::BlockedByStop});
      a.fate = RayFate::BlockedByStop;
      return a;
    }
    a.mask = m_iris->mask_transmission(a.p.x, a.p.y);
  }
  return a;
}

Vec3d LensSystem::normal_at(int i, const SurfaceArrival& a) const {
  // The normal points to +z.
  const SurfaceShape& shape = m_trace[i].shape;
  SurfaceNormal nn{0, 0, 1};
  switch (shape.kind) {
    case SurfaceKind::Flat: break;
    case SurfaceKind::Sphere: nn = sphere_normal(shape.curvature_per_mm, shape.radius_mm, a.p.x, a.p.y, a.pz); break;
    case SurfaceKind::Conic: nn = conic_normal(shape.curvature_per_mm, shape.conic_factor(), a.p.x, a.p.y, a.pz); break;
    case SurfaceKind::EvenAsphere: nn = even_asphere_normal(a.radial, a.axial, a.p.x, a.p.y); break;
  }
  return {nn.x, nn.y, nn.z};
}

double LensSystem::eta_at(int i, bool toward_scene, bool per_ray_index, double wavelength_nm) const {
  const TraceSurface& s = m_trace[i];
  if (!per_ray_index) return toward_scene ? s.eta_from_film : s.eta_from_scene;
  const double n_behind = m_media[size_t(s.medium_behind)].index_at(wavelength_nm);
  const double n_in_front = m_media[size_t(s.medium_in_front)].index_at(wavelength_nm);
  return toward_scene ? n_behind / n_in_front : n_in_front / n_behind;
}

template <bool FromFilm>
TraceOutcome LensSystem::trace(const LensRay& in, LensRay* out, std::vector<LensHit>* path, double wavelength_nm) const {
  // At the d line every medium's index is its nd: the precomputed ratios are exact there.
  const bool per_ray_index = m_dispersive && wavelength_nm != kWavelengthD_nm;
  Vec3d o = in.origin;
  Vec3d d = in.direction;
  double transmission = 1.0;
  const int n = int(m_trace.size());
  for (int step = 0; step < n; ++step) {
    const int i = FromFilm ? n - 1 - step : step;
    const TraceSurface& s = m_trace[i];
    // 1, 2. Intersection and aperture test.
    const SurfaceArrival a = arrive<FromFilm>(i, o, d, path);
    if (a.fate != RayFate::Passed) return {a.fate, i};
    if (s.iris) transmission = a.mask;
    const Vec3d& p = a.p;
    // 3. Refraction.
    if (s.refracts) {
      // Toward the scene the incident ray runs along the normal.
      const Vec3d normal = normal_at(i, a);
      const double eta = eta_at(i, FromFilm, per_ray_index, wavelength_nm);
      const double cos_i = FromFilm ? dot(normal, d) : -dot(normal, d);
      const double sin2_t = eta * eta * (1.0 - cos_i * cos_i);
      if (sin2_t > 1.0) {
        if (path) path->push_back({i, p, RayFate::TotalInternalReflection});
        return {RayFate::TotalInternalReflection, i};
      }
      const double cos_t = std::sqrt(1.0 - sin2_t);
      const double k = (eta * cos_i - cos_t) * (FromFilm ? -1.0 : 1.0);
      d = Vec3d{eta * d.x + k * normal.x, eta * d.y + k * normal.y, eta * d.z + k * normal.z};
    }
    o = p;
    if (path) path->push_back({i, p, RayFate::Passed});
  }
  if (out) *out = {o, d};
  return {RayFate::Passed, -1, transmission};
}

TraceOutcome LensSystem::trace_from_film(const LensRay& in, LensRay* out, std::vector<LensHit>* path,
                                         double wavelength_nm) const {
  return trace<true>(in, out, path, wavelength_nm);
}

namespace {

// One surface for a batch of rays travelling toward the scene: the scalar trace's three
// steps without early exits, so every lane does the same work; `code` holds 0 while a ray is
// alive, else 1 + its RayFate, and `died_at` the surface. Dead lanes keep computing on stale
// (possibly non-finite) values, which is harmless and never stored.
// Cloned for AVX-512 and AVX2 and picked at load time (GCC function multiversioning).
struct BatchSurface {
  double vertex_z;
  SurfaceShape shape;
  double aperture_radius2, eta;
  const double* eta_per_ray;  // spectral batches: each ray's eta (else nullptr: `eta` for all)
  bool refracts;
  int block_code;
  int index;
};

// `asphere` holds the even asphere's crossings (intersect_even_asphere_batch), else null;
// with EtaPerRay each ray refracts with its own eta (surface.eta_per_ray: spectral batches).
// TowardScene false: the rays travel toward the film (trace_from_scene_batch), and Snell's
// law takes the incident cosine against the normal's opposite, as trace<false> does.
template <SurfaceKind Kind, bool Refracts, bool NearRoot, bool EtaPerRay = false, bool TowardScene = true>
__attribute__((always_inline)) inline void trace_batch_loop(const BatchSurface& surface, int n, double* __restrict ox,
                                                            double* __restrict oy, double* __restrict oz,
                                                            double* __restrict dx, double* __restrict dy,
                                                            double* __restrict dz, int* __restrict code,
                                                            int* __restrict died_at,
                                                            const AsphereBatchResult* __restrict asphere = nullptr) {
  // Locals, so that the stores to the ray arrays cannot be taken to alias the constants.
  const double vertex_z = surface.vertex_z, radius = surface.shape.radius_mm;
  const double inv_radius = surface.shape.curvature_per_mm;
  const double aperture_radius2 = surface.aperture_radius2, eta_all = surface.eta;
  const double* __restrict eta_per_ray = surface.eta_per_ray;
  const int block_code = surface.block_code, index = surface.index;
  const int miss_code = 1 + int(RayFate::MissedSurface);
  const int tir_code = 1 + int(RayFate::TotalInternalReflection);
  const double conic_c = surface.shape.curvature_per_mm, conic_factor = surface.shape.conic_factor();
  constexpr bool kFlat = Kind == SurfaceKind::Flat;
  constexpr bool kConic = Kind == SurfaceKind::Conic, kAsphere = Kind == SurfaceKind::EvenAsphere;
  for (int i = 0; i < n; ++i) {
    const double x = ox[i], y = oy[i], zr = oz[i] - vertex_z;
    const double ux = dx[i], uy = dy[i], uz = dz[i];
    // 1. Intersection.
    SurfaceCrossing crossing;
    if constexpr (kFlat) crossing = intersect_flat(zr, uz);
    else if constexpr (kConic) crossing = intersect_conic<TowardScene>(conic_c, conic_factor, x, y, zr, ux, uy, uz);
    else if constexpr (kAsphere) crossing = {asphere->t[i], true};  // a NaN t (none found) is a miss below
    else crossing = intersect_sphere<NearRoot>(radius, x, y, zr, ux, uy, uz);
    const double t = crossing.t;
    const double px = x + t * ux, py = y + t * uy, pzr = zr + t * uz;
    // SurfaceShape::on_vertex_side
    bool on_cap = true;
    if constexpr (kConic) on_cap = !(1.0 + conic_factor * conic_c * pzr < 0);
    else if constexpr (!kFlat && !kAsphere) on_cap = !(radius * (pzr + radius) <= 0);
    const bool miss = !crossing.real | !(t > 0) | !on_cap;
    // 2. Aperture test (an even asphere crossed outside its extent is blocked by its rim).
    bool blocked = px * px + py * py > aperture_radius2;
    if constexpr (kAsphere) blocked |= asphere->t[i] == -std::numeric_limits<double>::infinity();
    int new_code = (kAsphere && blocked) ? block_code : (miss ? miss_code : (blocked ? block_code : 0));
    // 3. Refraction.
    double vx = ux, vy = uy, vz = uz;
    if constexpr (Refracts) {
      const double eta = EtaPerRay ? eta_per_ray[i] : eta_all;
      SurfaceNormal nn;
      if constexpr (kFlat) nn = SurfaceNormal{0, 0, 1};
      else if constexpr (kConic) nn = conic_normal(conic_c, conic_factor, px, py, pzr);
      else if constexpr (kAsphere) nn = even_asphere_normal(asphere->radial[i], asphere->axial[i], px, py);
      else nn = sphere_normal(inv_radius, radius, px, py, pzr);
      const double nx = nn.x, ny = nn.y, nz = nn.z;
      const double cos_i = nx * ux + ny * uy + nz * uz;
      const double sin2_t = eta * eta * (1.0 - cos_i * cos_i);
      const double cos_t = std::sqrt(std::max(1.0 - sin2_t, 0.0));
      // Toward the scene the incident ray runs along the normal (cos_i > 0): k = cos_t -
      // eta cos_i; toward the film against it, and with cos_i' = -cos_i, k = eta cos_i' - cos_t.
      const double k = TowardScene ? cos_t - eta * cos_i : -(cos_t + eta * cos_i);
      new_code = new_code != 0 ? new_code : (sin2_t > 1.0 ? tir_code : 0);
      vx = eta * ux + k * nx;
      vy = eta * uy + k * ny;
      vz = eta * uz + k * nz;
    }
    const bool alive = code[i] == 0;
    const bool go_on = alive & (new_code == 0);
    code[i] = alive ? new_code : code[i];
    died_at[i] = (alive & (new_code != 0)) ? index : died_at[i];
    ox[i] = go_on ? px : x;
    oy[i] = go_on ? py : y;
    oz[i] = go_on ? pzr + vertex_z : oz[i];
    if constexpr (Refracts) {
      dx[i] = go_on ? vx : ux;
      dy[i] = go_on ? vy : uy;
      dz[i] = go_on ? vz : uz;
    }
  }
}

__attribute__((target_clones("avx512f", "avx2", "default")))
void trace_batch_surface(const BatchSurface& s, int n, double* __restrict ox, double* __restrict oy,
                         double* __restrict oz, double* __restrict dx, double* __restrict dy, double* __restrict dz,
                         int* __restrict code, int* __restrict died_at) {
  // This dispatch keeps the one from before the surface model: GCC's code for the loops, and
  // with it the last bits of the results (it contracts multiply-adds), depends on it, and
  // spherical lenses trace bit for bit as they did.
  constexpr SurfaceKind kSphere = SurfaceKind::Sphere, kFlat = SurfaceKind::Flat;
  const bool flat = s.shape.kind == SurfaceKind::Flat;
  const int variant = (flat ? 4 : 0) | (s.refracts ? 2 : 0) | (sphere_near_root(s.shape.radius_mm, true) ? 1 : 0);
  if (s.refracts && s.eta_per_ray != nullptr) {
    switch (variant) {
      case 2: return trace_batch_loop<kSphere, true, false, true>(s, n, ox, oy, oz, dx, dy, dz, code, died_at);
      case 3: return trace_batch_loop<kSphere, true, true, true>(s, n, ox, oy, oz, dx, dy, dz, code, died_at);
      default: return trace_batch_loop<kFlat, true, false, true>(s, n, ox, oy, oz, dx, dy, dz, code, died_at);
    }
  }
  switch (variant) {
    case 0: return trace_batch_loop<kSphere, false, false>(s, n, ox, oy, oz, dx, dy, dz, code, died_at);
    case 1: return trace_batch_loop<kSphere, false, true>(s, n, ox, oy, oz, dx, dy, dz, code, died_at);
    case 2: return trace_batch_loop<kSphere, true, false>(s, n, ox, oy, oz, dx, dy, dz, code, died_at);
    case 3: return trace_batch_loop<kSphere, true, true>(s, n, ox, oy, oz, dx, dy, dz, code, died_at);
    case 4: case 5: return trace_batch_loop<kFlat, false, false>(s, n, ox, oy, oz, dx, dy, dz, code, died_at);
    default: return trace_batch_loop<kFlat, true, false>(s, n, ox, oy, oz, dx, dy, dz, code, died_at);
  }
}

// Conics and even aspheres, kept apart from trace_batch_surface so that its code (and the
// spheres' last bits) stays as it was.
__attribute__((target_clones("avx512f", "avx2", "default")))
void trace_batch_aspheric_surface(const BatchSurface& s, int n, double* __restrict ox, double* __restrict oy,
                                  double* __restrict oz, double* __restrict dx, double* __restrict dy,
                                  double* __restrict dz, int* __restrict code, int* __restrict died_at) {
  constexpr SurfaceKind kConic = SurfaceKind::Conic, kAsphere = SurfaceKind::EvenAsphere;
  const bool per_ray = s.refracts && s.eta_per_ray != nullptr;
  if (s.shape.kind == kConic) {
    if (per_ray) return trace_batch_loop<kConic, true, false, true>(s, n, ox, oy, oz, dx, dy, dz, code, died_at);
    if (s.refracts) return trace_batch_loop<kConic, true, false>(s, n, ox, oy, oz, dx, dy, dz, code, died_at);
    return trace_batch_loop<kConic, false, false>(s, n, ox, oy, oz, dx, dy, dz, code, died_at);
  }
  alignas(64) AsphereBatchResult crossings;
  intersect_even_asphere_batch(s.shape, s.vertex_z, n, ox, oy, oz, dx, dy, dz, code, crossings);
  if (per_ray)
    return trace_batch_loop<kAsphere, true, false, true>(s, n, ox, oy, oz, dx, dy, dz, code, died_at, &crossings);
  if (s.refracts) return trace_batch_loop<kAsphere, true, false>(s, n, ox, oy, oz, dx, dy, dz, code, died_at, &crossings);
  return trace_batch_loop<kAsphere, false, false>(s, n, ox, oy, oz, dx, dy, dz, code, died_at, &crossings);
}

// trace_batch_surface and its conic case for rays travelling toward the film
// (trace_from_scene_batch), in a function of its own so that the film -> scene code stays
// as it was.
__attribute__((target_clones("avx512f", "avx2", "default")))
void trace_batch_surface_toward_film(const BatchSurface& s, int n, double* __restrict ox, double* __restrict oy,
                                     double* __restrict oz, double* __restrict dx, double* __restrict dy,
                                     double* __restrict dz, int* __restrict code, int* __restrict died_at) {
  constexpr SurfaceKind kSphere = SurfaceKind::Sphere, kFlat = SurfaceKind::Flat, kConic = SurfaceKind::Conic;
  const bool per_ray = s.refracts && s.eta_per_ray != nullptr;
  if (s.shape.kind == kConic) {
    if (per_ray) return trace_batch_loop<kConic, true, false, true, false>(s, n, ox, oy, oz, dx, dy, dz, code, died_at);
    if (s.refracts) return trace_batch_loop<kConic, true, false, false, false>(s, n, ox, oy, oz, dx, dy, dz, code, died_at);
    return trace_batch_loop<kConic, false, false, false, false>(s, n, ox, oy, oz, dx, dy, dz, code, died_at);
  }
  if (s.shape.kind == kFlat) {
    if (per_ray) return trace_batch_loop<kFlat, true, false, true, false>(s, n, ox, oy, oz, dx, dy, dz, code, died_at);
    if (s.refracts) return trace_batch_loop<kFlat, true, false, false, false>(s, n, ox, oy, oz, dx, dy, dz, code, died_at);
    return trace_batch_loop<kFlat, false, false, false, false>(s, n, ox, oy, oz, dx, dy, dz, code, died_at);
  }
  const bool near = sphere_near_root(s.shape.radius_mm, false);
  if (per_ray)
    return near ? trace_batch_loop<kSphere, true, true, true, false>(s, n, ox, oy, oz, dx, dy, dz, code, died_at)
                : trace_batch_loop<kSphere, true, false, true, false>(s, n, ox, oy, oz, dx, dy, dz, code, died_at);
  if (s.refracts)
    return near ? trace_batch_loop<kSphere, true, true, false, false>(s, n, ox, oy, oz, dx, dy, dz, code, died_at)
                : trace_batch_loop<kSphere, true, false, false, false>(s, n, ox, oy, oz, dx, dy, dz, code, died_at);
  return near ? trace_batch_loop<kSphere, false, true, false, false>(s, n, ox, oy, oz, dx, dy, dz, code, died_at)
              : trace_batch_loop<kSphere, false, false, false, false>(s, n, ox, oy, oz, dx, dy, dz, code, died_at);
}

}  // namespace

void LensSystem::medium_indices(int medium, const IndexTable::Positions& positions, double* n) const {
  const Medium& m = m_media[size_t(medium)];
  if (!m.dispersive()) {
    std::fill(n, n + positions.count, m.nd());
    return;
  }
  (*m_index_tables)[size_t(medium)].evaluate(positions, n);
}

void LensSystem::trace_from_film_batch(LensRayBatch& batch) const {
  static_assert(IndexTable::Positions::kCapacity == LensRayBatch::kCapacity);
  LR_CHECK(batch.count >= 0 && batch.count <= LensRayBatch::kCapacity);
  alignas(64) int code[LensRayBatch::kCapacity] = {};
  const int n = batch.count;
  for (int i = 0; i < n; ++i) batch.surface[i] = -1, batch.transmission[i] = 1.0;
  // Spectral: each ray's indices on the film side and the scene side of the surface at
  // hand; walking toward the scene, the scene side of one surface is the film side of the
  // next (the two buffers swap roles). The rays' places among the table knots are found once.
  const bool per_ray = batch.spectral && m_dispersive;
  IndexTable::Positions positions;
  alignas(64) double index_buffers[2][LensRayBatch::kCapacity];
  double* n_film_side = index_buffers[0];
  double* n_scene_side = index_buffers[1];
  alignas(64) double eta_per_ray[LensRayBatch::kCapacity];
  if (per_ray) {
    IndexTable::locate(batch.wavelength_nm, n, positions);
    medium_indices(m_trace.back().medium_behind, positions, n_film_side);
  }
  // With reflections: every lane's ray before and after each surface, for the choices
  // (finish_batch_reflections).
  std::vector<double> record;
  const auto record_rays = [&](int step) {
    double* r = record.data() + size_t(step) * 6 * LensRayBatch::kCapacity;
    for (const double* a : {batch.ox, batch.oy, batch.oz, batch.dx, batch.dy, batch.dz}) {
      std::copy(a, a + n, r);
      r += LensRayBatch::kCapacity;
    }
  };
  if (reflects()) {
    record.resize((m_trace.size() + 1) * 6 * LensRayBatch::kCapacity);
    record_rays(0);
  }
  for (int i = int(m_trace.size()) - 1; i >= 0; --i) {
    const TraceSurface& t = m_trace[i];
    if (per_ray) {
      medium_indices(t.medium_in_front, positions, n_scene_side);
      for (int j = 0; j < n; ++j) eta_per_ray[j] = n_film_side[j] / n_scene_side[j];
      std::swap(n_film_side, n_scene_side);
    }
    const BatchSurface s{.vertex_z = t.vertex_z_mm,
                         .shape = t.shape,
                         .aperture_radius2 = t.aperture_radius2_mm2,
                         .eta = t.eta_from_film,
                         .eta_per_ray = per_ray ? eta_per_ray : nullptr,
                         .refracts = t.refracts,
                         .block_code = 1 + int(t.block_fate),
                         .index = i};
    if (t.shape.kind == SurfaceKind::Flat || t.shape.kind == SurfaceKind::Sphere)
      trace_batch_surface(s, n, batch.ox, batch.oy, batch.oz, batch.dx, batch.dy, batch.dz, code, batch.surface);
    else
      trace_batch_aspheric_surface(s, n, batch.ox, batch.oy, batch.oz, batch.dx, batch.dy, batch.dz, code, batch.surface);
    if (t.iris) apply_iris_batch(batch, code);
    if (reflects()) record_rays(int(m_trace.size()) - i);
  }
  for (int i = 0; i < n; ++i) batch.fate[i] = code[i] == 0 ? RayFate::Passed : RayFate(code[i] - 1);
  if (reflects()) finish_batch_reflections(batch, record.data());
}

namespace {

// The unit normal (facing +z) at a point of the surface, vertex-relative height z: the
// shapes' own normals; for the even asphere from its sag's slope (the gradient of
// z + s(x^2 + y^2) is (2 s' x, 2 s' y, 1)).
SurfaceNormal normal_at_point(const SurfaceShape& shape, double x, double y, double z) {
  switch (shape.kind) {
    case SurfaceKind::Flat: break;
    case SurfaceKind::Sphere: return sphere_normal(shape.curvature_per_mm, shape.radius_mm, x, y, z);
    case SurfaceKind::Conic: return conic_normal(shape.curvature_per_mm, shape.conic_factor(), x, y, z);
    case SurfaceKind::EvenAsphere: {
      const double slope = even_asphere_sag(shape, x * x + y * y).slope;
      return even_asphere_normal(2.0 * slope, 1.0, x, y);
    }
  }
  return {0, 0, 1};
}

// The reflect-or-refract choice at a crossing of reflectance R (tir: past the critical angle,
// R = 1) by a ray that has made `reflections`: whether it reflects, and the factor on its
// weight where it does not.
// Drawn: with probability R while under the limit (weight unchanged), else refracts with
// weight 1 - R; TIR under the limit reflects without a draw.
// record, when set, receives the path made and its probability (LensPath).
struct DrawnChoices {
  ReflectionStream& stream;
  int limit;
  LensPath* record = nullptr;
  bool reflect(int surface, double R, bool tir, int reflections, double* refract_factor) {
    if (reflections >= limit) {
      *refract_factor = 1.0 - R;
      return false;
    }
    *refract_factor = 1.0;
    const bool reflects = tir || (R > 0 && stream.next_uniform() < R);
    if (record) {
      if (!tir) record->choice_probability *= reflects ? R : 1.0 - R;
      if (reflects) {
        LR_CHECK(record->count < LensPath::kCapacity);
        record->reflected_at[size_t(record->count++)] = surface;
      }
    }
    return reflects;
  }
  static constexpr double reflect_factor(double /*R*/) { return 1.0; }
};

// A given internal path with DrawnChoices' weights, and the probability that DrawnChoices
// makes it (0 for a choice it never makes: refracting at a total internal reflection, or
// reflecting past the limit).
struct ReplayedChoices {
  const LensPath& path;
  int limit;
  double probability = 1;
  bool reflect(int surface, double R, bool tir, int reflections, double* refract_factor) {
    const bool wanted = reflections < path.count && surface == path.reflected_at[size_t(reflections)];
    if (reflections >= limit) {
      *refract_factor = 1.0 - R;
      if (wanted) probability = 0;
      return false;
    }
    *refract_factor = 1.0;
    if (tir) {
      if (!wanted) probability = 0;
      return wanted;
    }
    probability *= wanted ? R : 1.0 - R;
    return wanted;
  }
  static constexpr double reflect_factor(double /*R*/) { return 1.0; }
};

// One path: reflects at at[0], then at at[1], refracts everywhere else; the weight takes R
// at each reflection and 1 - R at each refraction (the path's exact share of the power).
// reverse_probability, when set: times the probability that DrawnChoices (under `limit`)
// makes each choice for a ray traced along the path the other way, which at a crossing
// has made the path's reflections after it. The crossing of the film plane without a
// reflection ends a scene -> film trace: the reversed ray starts there, drawing nothing.
struct PrescribedChoices {
  std::array<int, 2> at;
  double* reverse_probability = nullptr;
  int limit = 0, film_plane = -1;
  bool reflect(int surface, double R, bool tir, int reflections, double* refract_factor) const {
    *refract_factor = 1.0 - R;
    const bool reflects = reflections < 2 && surface == at[size_t(reflections)];
    if (reverse_probability && !(surface == film_plane && !reflects)) {
      const int total = at[0] < 0 ? 0 : at[1] < 0 ? 1 : 2;
      const int made_by_reverse = total - reflections - (reflects ? 1 : 0);
      if (made_by_reverse >= limit) *reverse_probability *= reflects ? 0.0 : 1.0;
      else if (tir) *reverse_probability *= reflects ? 1.0 : 0.0;
      else *reverse_probability *= reflects ? R : 1.0 - R;
    }
    return reflects;
  }
  static double reflect_factor(double R) { return R; }
};

}  // namespace

// The reflect-or-refract choices of the batch's rays, drawn in the order
// trace_from_film_reflecting draws them, from the rays the vector code recorded before and
// after each surface: a lane that draws no reflection keeps its sequential result (weight
// times the sensor's 1 - R); one that reflects at surface i (or meets total internal
// reflection there) is traced on alone from its ray before i, its stream rewound to that
// choice, so that it is traced as trace_from_film_reflecting traces it.
void LensSystem::finish_batch_reflections(LensRayBatch& batch, const double* record) const {
  const int n_surfaces = int(m_trace.size());
  constexpr int kLanes = LensRayBatch::kCapacity;
  const auto at = [&](int step, int component, int lane) { return record[(size_t(step) * 6 + size_t(component)) * kLanes + size_t(lane)]; };
  const double film_factor = 1.0 - m_reflections.sensor_reflectance;
  for (int j = 0; j < batch.count; ++j) {
    const double wavelength_nm = batch.spectral && m_dispersive ? batch.wavelength_nm[j] : kWavelengthD_nm;
    ReflectionStream stream{batch.reflection_key[j]};
    batch.reflections[j] = 0;
    const bool alive = batch.fate[j] == RayFate::Passed;
    const int last = alive ? 0 : batch.surface[j];  // the last surface the lane reached
    int restart = -1;                                // surface at which the lane reflects
    uint32_t rewind = 0;
    for (int i = n_surfaces - 1, step = 0; i >= last; --i, ++step) {
      const TraceSurface& t = m_trace[i];
      if (!t.refracts) continue;
      if (!alive && i == last) {
        if (batch.fate[j] == RayFate::TotalInternalReflection) restart = i, rewind = stream.drawn;
        break;
      }
      const Vec3d d{at(step, 3, j), at(step, 4, j), at(step, 5, j)};
      const double px = at(step + 1, 0, j), py = at(step + 1, 1, j), pz = at(step + 1, 2, j) - t.vertex_z_mm;
      const SurfaceNormal nn = normal_at_point(t.shape, px, py, pz);
      const double cos_i = nn.x * d.x + nn.y * d.y + nn.z * d.z;
      const double R = surface_reflectance_at(i, false, cos_i, wavelength_nm);
      const uint32_t before = stream.drawn;
      if (R > 0 && stream.next_uniform() < R) {
        restart = i, rewind = before;
        break;
      }
    }
    if (restart < 0) {
      batch.transmission[j] *= film_factor;
      continue;
    }
    const int step = n_surfaces - 1 - restart;
    double weight = film_factor;
    if (m_iris && stop_index() > restart) {
      const int stop_step = n_surfaces - stop_index();  // the record just after the stop
      weight *= m_iris->mask_transmission(at(stop_step, 0, j), at(stop_step, 1, j));
    }
    const ReflectingRay r{.o = {at(step, 0, j), at(step, 1, j), at(step, 2, j)},
                          .d = {at(step, 3, j), at(step, 4, j), at(step, 5, j)},
                          .next = restart,
                          .toward_scene = true,
                          .weight = weight};
    stream.drawn = rewind;
    LensRay out;
    DrawnChoices choices{stream, m_reflections.max_reflections};
    const ReflectingTraceOutcome o = trace_reflecting(r, true, choices, &out, nullptr, wavelength_nm);
    batch.fate[j] = o.trace.fate;
    batch.surface[j] = o.trace.surface;
    batch.transmission[j] = o.trace.transmission;
    batch.reflections[j] = o.reflections;
    if (o.passed()) batch.set(j, out);
  }
}

// The iris step at the stop for the rays still alive there (their origins are the stop hits):
// outside the blades they die at the stop; the mask sets their transmission.
void LensSystem::apply_iris_batch(LensRayBatch& batch, int* code) const {
  const int n = batch.count;
  if (m_iris->has_blades()) {
    alignas(64) unsigned char inside[LensRayBatch::kCapacity];
    m_iris->test_inside(n, batch.ox, batch.oy, inside);
    const int blocked = 1 + int(RayFate::BlockedByStop);
    for (int i = 0; i < n; ++i)
      if (code[i] == 0 && !inside[i]) code[i] = blocked, batch.surface[i] = stop_index();
  }
  if (m_iris->mask())
    for (int i = 0; i < n; ++i)
      if (code[i] == 0) batch.transmission[i] = m_iris->mask_transmission(batch.ox[i], batch.oy[i]);
}

TraceOutcome LensSystem::trace_from_scene(const LensRay& in, LensRay* out, std::vector<LensHit>* path,
                                          double wavelength_nm) const {
  return trace<false>(in, out, path, wavelength_nm);
}

void LensSystem::trace_from_scene_batch(LensRayBatch& batch) const {
  LR_CHECK(batch.count >= 0 && batch.count <= LensRayBatch::kCapacity);
  const int n = batch.count;
  const bool per_ray = batch.spectral && m_dispersive;
  // The even asphere's batched root search runs toward the scene only: such a lens takes the
  // scalar trace, ray by ray.
  const bool vector_shapes = std::none_of(m_trace.begin(), m_trace.end(), [](const TraceSurface& t) {
    return t.shape.kind == SurfaceKind::EvenAsphere;
  });
  if (!vector_shapes) {
    for (int i = 0; i < n; ++i) {
      LensRay out;
      const TraceOutcome t = trace<false>(batch.ray(i), &out, nullptr, per_ray ? batch.wavelength_nm[i] : kWavelengthD_nm);
      batch.fate[i] = t.fate, batch.surface[i] = t.surface, batch.transmission[i] = t.transmission;
      if (t.passed()) batch.set(i, out);
    }
    return;
  }
  alignas(64) int code[LensRayBatch::kCapacity] = {};
  for (int i = 0; i < n; ++i) batch.surface[i] = -1, batch.transmission[i] = 1.0;
  // As trace_from_film_batch, front to back: the scene side of one surface is the film side
  // of the one before (index 0's scene side is air).
  IndexTable::Positions positions;
  alignas(64) double index_buffers[2][LensRayBatch::kCapacity];
  double* n_scene_side = index_buffers[0];
  double* n_film_side = index_buffers[1];
  alignas(64) double eta_per_ray[LensRayBatch::kCapacity];
  if (per_ray) {
    IndexTable::locate(batch.wavelength_nm, n, positions);
    medium_indices(m_trace.front().medium_in_front, positions, n_scene_side);
  }
  for (int i = 0; i < int(m_trace.size()); ++i) {
    const TraceSurface& t = m_trace[i];
    if (per_ray) {
      medium_indices(t.medium_behind, positions, n_film_side);
      for (int j = 0; j < n; ++j) eta_per_ray[j] = n_scene_side[j] / n_film_side[j];
      std::swap(n_scene_side, n_film_side);
    }
    const BatchSurface s{.vertex_z = t.vertex_z_mm,
                         .shape = t.shape,
                         .aperture_radius2 = t.aperture_radius2_mm2,
                         .eta = t.eta_from_scene,
                         .eta_per_ray = per_ray ? eta_per_ray : nullptr,
                         .refracts = t.refracts,
                         .block_code = 1 + int(t.block_fate),
                         .index = i};
    trace_batch_surface_toward_film(s, n, batch.ox, batch.oy, batch.oz, batch.dx, batch.dy, batch.dz, code, batch.surface);
    if (t.iris) apply_iris_batch(batch, code);
  }
  for (int i = 0; i < n; ++i) batch.fate[i] = code[i] == 0 ? RayFate::Passed : RayFate(code[i] - 1);
}

}  // namespace lr

namespace lr {

double ReflectionStream::next_uniform() {
  return bits_to_unit_double(mix_bits(key + 0x9e3779b97f4a7c15ULL * uint64_t(++drawn)));
}

void LensSystem::set_reflections(const LensReflections& reflections) {
  if (reflections.max_reflections < 0 || reflections.max_reflections > LensPath::kCapacity)
    throw InputError::for_option("--lens-reflections", "must be 0 (off) or a count up to " +
                                                           std::to_string(LensPath::kCapacity) + ", found " +
                                                           std::to_string(reflections.max_reflections));
  if (!(reflections.sensor_reflectance >= 0 && reflections.sensor_reflectance <= 1))
    throw InputError::for_option("--sensor-reflectance", "must be a reflectance in [0, 1], found " +
                                                             format_mm(reflections.sensor_reflectance));
  m_reflections = reflections;
  update_coatings();
}

LensSystem LensSystem::sequential() const {
  LensSystem copy = *this;
  copy.m_reflections.max_reflections = 0;
  return copy;
}

void LensSystem::update_coatings() {
  const auto& specs = m_prescription.surfaces;
  for (size_t i = 0; i < m_surfaces.size(); ++i) {
    Surface& s = m_surfaces[i];
    const int medium_in_front = i == 0 ? 0 : m_surfaces[i - 1].medium_behind;
    const bool air_in_front = medium_in_front == 0, air_behind = s.medium_behind == 0;
    // The layers face the air; on a glass-glass (or air-air) surface the scene.
    s.coating_from_scene_side = air_in_front || !air_behind;
    if (specs[i].coating) s.coating = *specs[i].coating;
    else if (air_in_front != air_behind && m_reflections.default_coating) s.coating = *m_reflections.default_coating;
    else s.coating = Coating{.layers = {}, .name = "none"};
  }
}

double LensSystem::surface_reflectance_at(int surface, bool toward_film, double cos_incident, double wavelength_nm) const {
  const TraceSurface& t = m_trace[size_t(surface)];
  if (!t.refracts) return 0;
  const Surface& s = m_surfaces[size_t(surface)];
  const bool per_ray_index = m_dispersive && wavelength_nm != kWavelengthD_nm;
  const double eta = eta_at(surface, !toward_film, per_ray_index, wavelength_nm);
  const double sin2_t = eta * eta * (1.0 - cos_incident * cos_incident);
  if (sin2_t > 1.0) return 1.0;
  const double cos_t = std::sqrt(1.0 - sin2_t);
  const double n_front = per_ray_index ? m_media[size_t(t.medium_in_front)].index_at(wavelength_nm) : s.ior_in_front;
  const double n_back = per_ray_index ? m_media[size_t(t.medium_behind)].index_at(wavelength_nm) : s.ior_behind;
  const double n_from = toward_film ? n_front : n_back, n_to = toward_film ? n_back : n_front;
  // The light meets the layers in their listed order when it comes from the side they are
  // listed from.
  const bool from_listed_side = toward_film == s.coating_from_scene_side;
  return surface_reflectance(s.coating, n_from, n_to, cos_incident, cos_t, wavelength_nm, from_listed_side);
}

template <class Choices>
ReflectingTraceOutcome LensSystem::trace_reflecting(ReflectingRay r, bool from_film, Choices& choices, LensRay* out,
                                                    std::vector<LensHit>* path, double wavelength_nm) const {
  const bool per_ray_index = m_dispersive && wavelength_nm != kWavelengthD_nm;
  const int n = int(m_trace.size());
  const double sensor_r = m_reflections.sensor_reflectance;
  const auto end = [&](RayFate fate, int surface) {
    const bool left = fate == RayFate::Passed || fate == RayFate::LeftBackward;
    return ReflectingTraceOutcome{{fate, surface, left ? r.weight : 0.0}, r.reflections, r.reflected_at};
  };
  // Each crossing of a surface, of the film plane, or the exit, until the ray leaves or dies.
  // A ray crosses at most 2 (limit + 1) n surfaces (limit reflections, each a reversal).
  for (;;) {
    if (r.next < 0) {
      // Out of the front: the camera's ray, or light reflected back to the scene.
      if (!from_film) return end(RayFate::LeftBackward, 0);
      if (out) *out = {r.o, r.d};
      return end(RayFate::Passed, -1);
    }
    if (r.next == n) {
      // At the film plane: the light tracer's ray lands (the sensor records 1 - R_s of it, or
      // it reflects); the camera's ray came back to the film it started from.
      double refract_factor = 1.0;
      const bool reflect = sensor_r > 0 && choices.reflect(n, sensor_r, false, r.reflections, &refract_factor);
      if (!reflect) {
        if (from_film) return end(RayFate::LeftBackward, n - 1);
        if (sensor_r > 0) r.weight *= refract_factor;
        if (out) *out = {r.o, r.d};
        return end(RayFate::Passed, -1);
      }
      r.weight *= choices.reflect_factor(sensor_r);
      const double t = -r.o.z / r.d.z;
      r.o = Vec3d{r.o.x + t * r.d.x, r.o.y + t * r.d.y, 0.0};
      r.d.z = -r.d.z;
      if (path) path->push_back({n, r.o, RayFate::Passed});  // index n: the film plane
      if (r.reflections < 2) r.reflected_at[size_t(r.reflections)] = n;
      r.toward_scene = true, r.next = n - 1, ++r.reflections;
      continue;
    }
    const int i = r.next;
    const TraceSurface& s = m_trace[i];
    const SurfaceArrival a = r.toward_scene ? arrive<true>(i, r.o, r.d, path) : arrive<false>(i, r.o, r.d, path);
    if (a.fate != RayFate::Passed) return end(a.fate, i);
    if (s.iris) r.weight *= a.mask;
    bool reflect = false;
    if (s.refracts) {
      const Vec3d normal = normal_at(i, a);
      const double eta = eta_at(i, r.toward_scene, per_ray_index, wavelength_nm);
      const double cos_i = r.toward_scene ? dot(normal, r.d) : -dot(normal, r.d);
      const double sin2_t = eta * eta * (1.0 - cos_i * cos_i);
      double refract_factor = 1.0;
      if (sin2_t > 1.0) {
        // Total internal reflection: R = 1, no choice to draw.
        if (!choices.reflect(i, 1.0, true, r.reflections, &refract_factor)) {
          if (path) path->push_back({i, a.p, RayFate::TotalInternalReflection});
          return end(RayFate::TotalInternalReflection, i);
        }
        reflect = true;
      } else {
        const double R = surface_reflectance_at(i, !r.toward_scene, cos_i, wavelength_nm);
        reflect = choices.reflect(i, R, false, r.reflections, &refract_factor);
        r.weight *= reflect ? choices.reflect_factor(R) : refract_factor;
        if (!reflect) {
          const double cos_t = std::sqrt(1.0 - sin2_t);
          const double k = (eta * cos_i - cos_t) * (r.toward_scene ? -1.0 : 1.0);
          r.d = Vec3d{eta * r.d.x + k * normal.x, eta * r.d.y + k * normal.y, eta * r.d.z + k * normal.z};
        }
      }
      if (reflect) {
        const double dn = 2.0 * dot(r.d, normal);
        r.d = normalize(Vec3d{r.d.x - dn * normal.x, r.d.y - dn * normal.y, r.d.z - dn * normal.z});
        r.toward_scene = !r.toward_scene;
        if (r.reflections < 2) r.reflected_at[size_t(r.reflections)] = i;
        ++r.reflections;
      }
    }
    r.o = a.p;
    if (path) path->push_back({i, a.p, RayFate::Passed});
    r.next += r.toward_scene ? -1 : 1;
  }
}

ReflectingTraceOutcome LensSystem::trace_from_film_reflecting(const LensRay& in, ReflectionStream& stream, LensRay* out,
                                                              std::vector<LensHit>* path, double wavelength_nm,
                                                              LensPath* lens_path) const {
  const ReflectingRay r{.o = in.origin, .d = in.direction, .next = int(m_trace.size()) - 1, .toward_scene = true,
                        .weight = 1.0 - m_reflections.sensor_reflectance};
  if (lens_path) *lens_path = {};
  DrawnChoices choices{stream, m_reflections.max_reflections, lens_path};
  return trace_reflecting(r, true, choices, out, path, wavelength_nm);
}

ReflectingTraceOutcome LensSystem::trace_from_scene_reflecting(const LensRay& in, ReflectionStream& stream,
                                                               LensRay* out, std::vector<LensHit>* path,
                                                               double wavelength_nm, LensPath* lens_path) const {
  const ReflectingRay r{.o = in.origin, .d = in.direction, .next = 0, .toward_scene = false};
  if (lens_path) *lens_path = {};
  DrawnChoices choices{stream, m_reflections.max_reflections, lens_path};
  return trace_reflecting(r, false, choices, out, path, wavelength_nm);
}

ReflectingTraceOutcome LensSystem::trace_from_film_replaying(const LensRay& in, const LensPath& lens_path, LensRay* out,
                                                             double wavelength_nm, double* choice_probability) const {
  const ReflectingRay r{.o = in.origin, .d = in.direction, .next = int(m_trace.size()) - 1, .toward_scene = true,
                        .weight = 1.0 - m_reflections.sensor_reflectance};
  ReplayedChoices choices{lens_path, m_reflections.max_reflections};
  const ReflectingTraceOutcome o = trace_reflecting(r, true, choices, out, nullptr, wavelength_nm);
  *choice_probability = o.passed() && o.reflections == lens_path.count ? choices.probability : 0.0;
  return o;
}

ReflectingTraceOutcome LensSystem::trace_from_scene_replaying(const LensRay& in, const LensPath& lens_path,
                                                              LensRay* out, double wavelength_nm,
                                                              double* choice_probability) const {
  const ReflectingRay r{.o = in.origin, .d = in.direction, .next = 0, .toward_scene = false};
  ReplayedChoices choices{lens_path, m_reflections.max_reflections};
  const ReflectingTraceOutcome o = trace_reflecting(r, false, choices, out, nullptr, wavelength_nm);
  *choice_probability = o.passed() && o.reflections == lens_path.count ? choices.probability : 0.0;
  return o;
}

std::vector<std::array<int, 2>> LensSystem::two_reflection_paths_from_scene() const {
  std::vector<int> reflecting;
  for (int i = 0; i < int(m_trace.size()); ++i)
    if (m_trace[size_t(i)].refracts) reflecting.push_back(i);
  if (m_reflections.sensor_reflectance > 0) reflecting.push_back(int(m_trace.size()));
  std::vector<std::array<int, 2>> paths;
  for (size_t b = 0; b < reflecting.size(); ++b)
    for (size_t a = 0; a < b; ++a) paths.push_back({reflecting[b], reflecting[a]});
  return paths;
}

ReflectingTraceOutcome LensSystem::trace_ghost_from_scene(const LensRay& in, std::array<int, 2> reflect_at, LensRay* out,
                                                          double wavelength_nm, double* film_probability) const {
  const ReflectingRay r{.o = in.origin, .d = in.direction, .next = 0, .toward_scene = false};
  *film_probability = 1;
  PrescribedChoices choices{reflect_at, film_probability, m_reflections.max_reflections, int(m_trace.size())};
  const ReflectingTraceOutcome o = trace_reflecting(r, false, choices, out, nullptr, wavelength_nm);
  if (!o.passed()) *film_probability = 0;
  return o;
}

LensPath LensPath::reversed() const {
  LensPath r;
  r.count = count;
  for (int i = 0; i < count; ++i) r.reflected_at[size_t(i)] = reflected_at[size_t(count - 1 - i)];
  return r;
}

ReflectingTraceOutcome LensSystem::trace_from_film_along(const LensRay& in, std::array<int, 2> reflect_at, LensRay* out,
                                                         std::vector<LensHit>* path, double wavelength_nm) const {
  const ReflectingRay r{.o = in.origin, .d = in.direction, .next = int(m_trace.size()) - 1, .toward_scene = true,
                        .weight = 1.0 - m_reflections.sensor_reflectance};
  PrescribedChoices choices{reflect_at};
  return trace_reflecting(r, true, choices, out, path, wavelength_nm);
}

ReflectingTraceOutcome LensSystem::trace_from_scene_along(const LensRay& in, std::array<int, 2> reflect_at, LensRay* out,
                                                          std::vector<LensHit>* path, double wavelength_nm) const {
  const ReflectingRay r{.o = in.origin, .d = in.direction, .next = 0, .toward_scene = false};
  PrescribedChoices choices{reflect_at};
  return trace_reflecting(r, false, choices, out, path, wavelength_nm);
}

}  // namespace lr
