#include "render/manifold_joins.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>

#include "core/rng.h"
#include "optics/glass.h"
#include "render/manifold.h"

namespace lr {

namespace {

// The highlights join's rates (set_highlight_rates): the pilot's joins and fixed seed; the
// joins a triangle needs in it and how many times over they must cover their pixels for a
// rate of its own (a lower rate where the pilot saw only part of the reflections would starve
// them); the splats per camera sample the rate aims at in those pixels (session 16 found a
// quarter of the joins on the Cornell box, some 500 splats per sample there, gave the same
// image), and the lowest rate. kPilotRowStride: pixel ids, row by row (no film is that wide).
constexpr int kPilotJoins = 4096;
constexpr uint64_t kPilotSeed = 0x5eed0f1a;
constexpr int kPilotJoinsPerRate = 64;
constexpr size_t kPilotCoverage = 4;
constexpr double kHighlightSplatsPerSample = 16;
constexpr double kMinHighlightRate = 1.0 / 64;
constexpr int64_t kPilotRowStride = int64_t(1) << 32;

// Shadow rays stop this fraction short of their far end (as bdpt.cpp's).
constexpr float kShadowRayShortening = 1e-4f;
// The camera's reflection point and the solver's count as one where they lie this close,
// relative to the object's radius (two reflections on one object lie far apart).
constexpr double kSamePointTolerance = 1e-3;

// Seeds of reflections: per direction bin from an object's centre (a latitude-longitude
// grid), the mesh vertex nearest to where that direction leaves the bounding sphere.
constexpr int kSeedRows = 16, kSeedColumns = 32;

int seed_bin(Vec3d d) {
  const double theta = std::acos(std::clamp(d.y, -1.0, 1.0)), phi = std::atan2(d.z, d.x) + std::numbers::pi;
  const int i = std::min(kSeedRows - 1, int(theta / std::numbers::pi * kSeedRows));
  const int j = std::min(kSeedColumns - 1, int(phi / (2 * std::numbers::pi) * kSeedColumns));
  return i * kSeedColumns + j;
}

// The solid angle of a sphere (centre, radius) from point p: 2π (1 - cos α) with
// sin α = r / d, and 2π from inside it.
double sphere_solid_angle(Vec3d p, Vec3d centre, double radius) {
  const double d2 = length_squared(centre - p), r2 = radius * radius;
  return d2 > r2 ? 2 * std::numbers::pi * (1 - std::sqrt(1 - r2 / d2)) : 2 * std::numbers::pi;
}

using Chain = ManifoldJoins::Chain;

// The chains on one object, in the order the draws run through them.
constexpr Chain kSingleObjectChains[] = {Chain::Reflection, Chain::Refraction, Chain::InternalReflection,
                                         Chain::TwoInternalReflections};

// The share of a chain kind in an object's weight: glass throws most of its light by
// refraction (Fresnel: some 4% reflects at normal incidence, more toward grazing); the paths
// reflected inside it carry a few per cent of its light, but they are where the camera finds
// the lamp only by hitting it (its small images inside the glass), so they get a share
// beside the others' (weights are relative: the reflection's and refraction's 1 : 3 stay).
double kind_share(bool refracts, Chain kind) {
  if (!refracts) return kind == Chain::Reflection ? 1.0 : 0.0;
  switch (kind) {
    case Chain::Reflection:
    case Chain::TwoReflections:
      return 0.25;
    case Chain::Refraction:
      return 0.75;
    case Chain::InternalReflection:
      return 0.15;
    case Chain::TwoInternalReflections:
      return 0.1;
  }
  return 0.0;
}

bool internal_kind(Chain kind) { return kind == Chain::InternalReflection || kind == Chain::TwoInternalReflections; }

// Snell's law for unit direction d meeting a surface of unit normal n (facing d's origin),
// from index eta_from into eta_to: the refracted unit direction (no total internal
// reflection inside a sphere: a chord meets it at the angle it entered by).
Vec3d refract_direction(Vec3d d, Vec3d n, double eta_from, double eta_to) {
  const double eta = eta_from / eta_to, cos_i = -dot(d, n);
  const double k = 1 - eta * eta * (1 - cos_i * cos_i);
  return d * eta + n * (eta * cos_i - std::sqrt(std::max(0.0, k)));
}

// Whether the segment from a to b passes through the sphere (centre, radius).
bool segment_crosses(Vec3d a, Vec3d b, Vec3d centre, double radius) {
  const Vec3d line = b - a;
  const double along = std::clamp(dot(centre - a, line) / dot(line, line), 0.0, 1.0);
  return length(a + line * along - centre) < radius;
}

Vec3d seed_bin_direction(int bin) {
  const double theta = (bin / kSeedColumns + 0.5) * std::numbers::pi / kSeedRows;
  const double phi = (bin % kSeedColumns + 0.5) * 2 * std::numbers::pi / kSeedColumns - std::numbers::pi;
  return {std::sin(theta) * std::cos(phi), std::cos(theta), std::sin(theta) * std::sin(phi)};
}

}  // namespace

ManifoldJoins::ManifoldJoins(const Accel& accel, const MaterialTable& materials, const LightSet& lights,
                             const CameraImportance& camera, Vec3f eye, int64_t film_pixels)
    : m_accel(accel), m_materials(materials), m_lights(lights), m_camera(camera), m_eye(vec_cast<double>(eye)) {
  const Scene& scene = accel.scene();
  for (size_t i = 0; i < scene.instances.size(); ++i) {
    const MeshInstance& inst = scene.instances[i];
    const Mesh& mesh = scene.meshes[size_t(inst.mesh)];
    if (mesh.indices.empty() || materials.material(mesh.material).roughness > kDeltaRoughness) continue;
    Vec3d lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
    for (const Vec3f& p : mesh.positions) {
      const Vec3d w = inst.world_from_object.apply_point(vec_cast<double>(p));
      lo = min(lo, w), hi = max(hi, w);
    }
    const Vec3d centre = (lo + hi) * 0.5;
    double radius = 0;
    for (const Vec3f& p : mesh.positions)
      radius = std::max(radius, length(inst.world_from_object.apply_point(vec_cast<double>(p)) - centre));
    const Material& material = materials.material(mesh.material);
    const bool refracts = materials.is_volume_boundary(mesh.material) && material.transmission > 0;
    SpecularObject object{uint32_t(i), centre, radius, refracts, material.ior, 0, {}};
    // A triangle at each vertex, and per seed bin the vertex nearest to the bin's point on
    // the bounding sphere (among all vertices of a small mesh; of a large one, among those
    // whose direction falls in the bin, or else the other bins' choices).
    std::vector<std::pair<uint32_t, uint8_t>> corner_of(mesh.positions.size(), {UINT32_MAX, 0});
    for (size_t t = 0; t < mesh.indices.size() / 3; ++t)
      for (uint8_t k = 0; k < 3; ++k)
        if (corner_of[mesh.indices[3 * t + k]].first == UINT32_MAX)
          corner_of[mesh.indices[3 * t + k]] = {uint32_t(t), k};
    std::vector<Vec3d> world(mesh.positions.size());
    for (size_t v = 0; v < world.size(); ++v)
      world[v] = inst.world_from_object.apply_point(vec_cast<double>(mesh.positions[v]));
    constexpr size_t kBins = size_t(kSeedRows * kSeedColumns);
    std::vector<uint32_t> candidates;
    if (world.size() > 4096) {
      std::vector<uint32_t> best(kBins, UINT32_MAX);
      std::vector<double> best_distance(kBins, 1e300);
      for (uint32_t v = 0; v < world.size(); ++v) {
        if (corner_of[v].first == UINT32_MAX || !(length(world[v] - centre) > 0)) continue;
        const int bin = seed_bin(normalize(world[v] - centre));
        const double d = length(world[v] - (centre + seed_bin_direction(bin) * radius));
        if (d < best_distance[size_t(bin)]) best_distance[size_t(bin)] = d, best[size_t(bin)] = v;
      }
      for (uint32_t v : best)
        if (v != UINT32_MAX) candidates.push_back(v);
    } else {
      for (uint32_t v = 0; v < world.size(); ++v)
        if (corner_of[v].first != UINT32_MAX) candidates.push_back(v);
    }
    if (candidates.empty()) continue;
    for (size_t bin = 0; bin < kBins; ++bin) {
      const Vec3d target = centre + seed_bin_direction(int(bin)) * radius;
      uint32_t nearest = candidates[0];
      for (uint32_t v : candidates)
        if (length_squared(world[v] - target) < length_squared(world[nearest] - target)) nearest = v;
      const auto [triangle, corner] = corner_of[nearest];
      object.seeds[bin] = {triangle, corner == 1 ? 1.0 : 0.0, corner == 2 ? 1.0 : 0.0};
    }
    m_objects.push_back(std::move(object));
  }
  for (SpecularObject& b : m_objects)
    for (const SpecularObject& a : m_objects)
      if (&a != &b) b.pairs_reaching += pair_weight(a, b);
  set_highlight_rates(film_pixels);
}

void ManifoldJoins::set_highlight_rates(int64_t film_pixels) {
  const std::vector<EmissiveTriangle>& emitters = m_lights.emissive_triangles();
  m_highlight_rate.assign(emitters.size(), 1.0f);
  if (m_objects.empty() || emitters.empty() || film_pixels <= 0) return;
  // The pilot: joins drawn as the light paths draw them (every rate 1 meanwhile), from light
  // points stratified over the light selection, with fixed numbers, so that every thread,
  // shard and resumed run gets the same rates; the pixels each triangle's joins land on.
  std::vector<std::vector<int64_t>> pixels(emitters.size());
  std::vector<int> joins(emitters.size(), 0);
  Pcg32 rng(kPilotSeed);
  for (int i = 0; i < kPilotJoins; ++i) {
    const float u_select = (float(i) + 0.5f) / float(kPilotJoins);
    const Vec2f u_point{float(rng.next_double()), float(rng.next_double())};
    const Vec2d u_join{rng.next_double(), rng.next_double()};
    if (m_lights.picks_distant(u_select)) continue;
    const std::optional<LightOrigin> y = m_lights.sample_origin(u_select, u_point);
    if (!y || y->triangle < 0 || size_t(y->triangle) >= emitters.size()) continue;
    const std::optional<HighlightJoin> join = draw_highlight(*y, u_join, kWavelengthD_nm, kMaxChainVertices + 1);
    if (!join) continue;
    const std::optional<CameraConnection> connection = m_camera.connect_through(
        join->request.point, join->request.front_point, join->request.front_pdf_per_mm2, kWavelengthD_nm);
    if (!connection) continue;
    ++joins[size_t(y->triangle)];
    pixels[size_t(y->triangle)].push_back(int64_t(std::floor(connection->raster.y)) * kPilotRowStride +
                                          int64_t(std::floor(connection->raster.x)));
  }
  // A triangle whose joins land on few pixels, each hit several times over (the pilot saw the
  // whole of its reflections), gets the rate that puts kHighlightSplatsPerSample splats per
  // camera sample into them: with one light path per camera sample, a triangle of selection
  // probability P puts rate P W H splats per sample of every pixel into its A pixels.
  for (size_t t = 0; t < emitters.size(); ++t) {
    std::vector<int64_t>& p = pixels[t];
    std::sort(p.begin(), p.end());
    const size_t covered = size_t(std::unique(p.begin(), p.end()) - p.begin());
    if (joins[t] < kPilotJoinsPerRate || covered * kPilotCoverage > size_t(joins[t]) || !(emitters[t].selection > 0))
      continue;
    // The pixels the reflections cover, from those the pilot hit: n joins spread evenly over A
    // pixels hit A (1 - e^(-n/A)) of them on average; solved for A by fixed-point iteration.
    const double n = joins[t], hit = double(covered);
    double area = hit;
    for (int k = 0; k < 32; ++k) area = hit / (1 - std::exp(-n / area));
    const double rate = kHighlightSplatsPerSample * area / (double(emitters[t].selection) * double(film_pixels));
    m_highlight_rate[t] = float(std::clamp(rate, kMinHighlightRate, 1.0));
  }
}

double ManifoldJoins::highlight_rate(const LightOrigin& y) const {
  return y.triangle >= 0 && size_t(y.triangle) < m_highlight_rate.size() ? double(m_highlight_rate[size_t(y.triangle)])
                                                                         : 1.0;
}

std::optional<Hit> ManifoldJoins::surface_along(const SpecularObject& object, Vec3d direction) const {
  const double outside = object.radius * 1.001 + 1e-6;
  const Ray3f inward{vec_cast<float>(object.centre + direction * outside), vec_cast<float>(-direction), 0.0f,
                     float(outside)};
  const std::optional<Hit> hit = m_accel.intersect(inward);
  return hit && hit->instance == object.instance ? hit : std::nullopt;
}

// The seed of a reflection point on the object for light point y: the seed bin's vertex for
// the bisector of the directions from the centre to y and to the eye (a sphere's reflection
// point lies near it; a plane's solution is found from any of its points).
std::optional<ChainVertex> ManifoldJoins::reflection_seed(const SpecularObject& object, Vec3d eye, Vec3d y) const {
  const Vec3d to_y = y - object.centre, to_eye = eye - object.centre;
  const Vec3d bisector = to_y / length(to_y) + to_eye / length(to_eye);
  const double len = length(bisector);
  if (!(len > 1e-6)) return std::nullopt;
  // The object's surface along the bisector, found from just outside its bounding sphere
  // inward (on a convex object the point nearest the answer); the binned vertex where that
  // ray meets something else first.
  const Vec3d direction = bisector / len;
  if (const std::optional<Hit> hit = surface_along(object, direction))
    return chain_vertex_at(m_accel.scene(), *hit, 1, 1, true);
  const SpecularObject::Seed& seed = object.seeds[size_t(seed_bin(direction))];
  ChainVertex v;
  v.instance = object.instance;
  v.triangle = seed.triangle;
  v.u = seed.u, v.v = seed.v;
  v.patch = shading_patch(m_accel.scene(), object.instance, seed.triangle);
  return v;
}

std::optional<ManifoldJoins::Chain> ManifoldJoins::chain_of(std::span<const Vec3f> x, std::span<const Vec3f> normals,
                                                            std::span<const uint32_t> instances, Vec3f after_last) {
  const size_t k = x.size();
  if (k < 1 || k > size_t(kMaxChainVertices) || normals.size() != k || instances.size() != k) return std::nullopt;
  bool reflected[kMaxChainVertices] = {};
  for (size_t i = 0; i < k; ++i) {
    const Vec3f next = i + 1 < k ? x[i + 1] : after_last;
    reflected[i] = dot(next - x[i], normals[i]) > 0;
  }
  if (k == 1) return reflected[0] ? std::optional(Chain::Reflection) : std::nullopt;
  const bool one_object =
      std::all_of(instances.begin(), instances.end(), [&](uint32_t i) { return i == instances[0]; });
  if (k == 2 && !one_object) return reflected[0] && reflected[1] ? std::optional(Chain::TwoReflections) : std::nullopt;
  // In and out by refraction, every vertex between them a reflection inside.
  if (!one_object || reflected[0] || reflected[k - 1] ||
      !std::all_of(reflected + 1, reflected + k - 1, [](bool r) { return r; }))
    return std::nullopt;
  return k == 2 ? Chain::Refraction : k == 3 ? Chain::InternalReflection : Chain::TwoInternalReflections;
}

int ManifoldJoins::vertices_of(Chain kind) {
  switch (kind) {
    case Chain::Reflection:
      return 1;
    case Chain::Refraction:
    case Chain::TwoReflections:
      return 2;
    case Chain::InternalReflection:
      return 3;
    case Chain::TwoInternalReflections:
      return 4;
  }
  return 0;
}

const ManifoldJoins::SpecularObject* ManifoldJoins::object_of(uint32_t instance) const {
  for (const SpecularObject& o : m_objects)
    if (o.instance == instance) return &o;
  return nullptr;
}

template <class Weight>
double ManifoldJoins::probability_of(const SpecularObject& object, Chain kind, const Weight& weight) const {
  double total = 0;
  for (const SpecularObject& o : m_objects)
    for (const Chain k : kSingleObjectChains) total += weight(o, k);
  return total > 0 ? weight(object, kind) / total : 0.0;
}

template <class Weight>
ManifoldJoins::ChainPick ManifoldJoins::pick_chain(double u, const Weight& weight, double total_of_others) const {
  double total = total_of_others;
  for (const SpecularObject& o : m_objects)
    for (const Chain k : kSingleObjectChains) total += weight(o, k);
  ChainPick last;
  if (!(total > 0)) return last;
  const double target = u * total;
  double sum = 0;
  for (const SpecularObject& o : m_objects)
    for (const Chain k : kSingleObjectChains) {
      const double w = weight(o, k);
      if (!(w > 0)) continue;
      last = {&o, nullptr, k, w / total, std::clamp((target - sum) / w, 0.0, std::nextafter(1.0, 0.0))};
      sum += w;
      if (sum > target) return last;
    }
  if (total_of_others > 0) {
    // Beyond the single chains: the caller's share, u rescaled within it.
    last = {nullptr, nullptr, Chain::TwoReflections, total_of_others / total,
            std::clamp((target - sum) / total_of_others, 0.0, std::nextafter(1.0, 0.0))};
  }
  return last;  // rounding left the target at the total: the last entry with a weight
}

double ManifoldJoins::pair_weight(const SpecularObject& a, const SpecularObject& b) const {
  return sphere_solid_angle(m_eye, a.centre, a.radius) * sphere_solid_angle(a.centre, b.centre, b.radius) /
         (4 * std::numbers::pi) * kind_share(a.refracts, Chain::Reflection) * kind_share(b.refracts, Chain::Reflection);
}

double ManifoldJoins::pairs_total(const LightOrigin& y) const {
  double total = 0;
  for (const SpecularObject& b : m_objects)
    if (b.pairs_reaching > 0)
      total += sphere_solid_angle(vec_cast<double>(y.position), b.centre, b.radius) * b.pairs_reaching;
  return total;
}

ManifoldJoins::ChainPick ManifoldJoins::pick_highlight_chain(double u, const LightOrigin& y) const {
  const double pairs = pairs_total(y);
  ChainPick pick = pick_chain(
      u, [&](const SpecularObject& o, Chain k) { return highlight_chain_weight(y, o, k); }, pairs);
  if (pick.object || !(pairs > 0)) return pick;
  // A pair (A, B): B by its solid angle from y times the pairs that reach it, then A by
  // pair_weight(A, B); each level's u rescaled within the drawn share, as pick_chain does.
  const double share = pick.probability;
  double target = pick.u_rescaled * pairs, sum = 0;
  const SpecularObject* second = nullptr;
  double second_weight = 0;
  for (const SpecularObject& b : m_objects) {
    const double w = sphere_solid_angle(vec_cast<double>(y.position), b.centre, b.radius) * b.pairs_reaching;
    if (!(w > 0)) continue;
    second = &b, second_weight = w;
    if ((sum += w) > target) break;
  }
  if (!second) return {};
  target = std::clamp((target - (sum - second_weight)) / second_weight, 0.0, std::nextafter(1.0, 0.0)) *
           second->pairs_reaching;
  sum = 0;
  ChainPick pair;
  for (const SpecularObject& a : m_objects) {
    if (&a == second) continue;
    const double w = pair_weight(a, *second);
    if (!(w > 0)) continue;
    pair = {&a, second, Chain::TwoReflections, share * (second_weight / pairs) * (w / second->pairs_reaching),
            std::clamp((target - sum) / w, 0.0, std::nextafter(1.0, 0.0))};
    if ((sum += w) > target) break;
  }
  return pair;
}

std::optional<ManifoldJoins::HighlightJoin> ManifoldJoins::draw_highlight(const LightOrigin& y, Vec2d u,
                                                                          double wavelength_nm, int max_depth) const {
  if (y.punctual || !(y.pdf > 0)) return std::nullopt;
  const double rate = highlight_rate(y);
  if (!(u.x < rate)) return std::nullopt;
  const ChainPick pick = pick_highlight_chain(std::min(u.x / rate, std::nextafter(1.0, 0.0)), y);
  // The chain's vertices and y within max_depth.
  if (!pick.object || vertices_of(pick.kind) + 1 > max_depth) return std::nullopt;
  const Vec3f eye = vec_cast<float>(m_eye);
  std::optional<Caustic> c;
  double u_front = pick.u_rescaled, p_seed = 1;
  InternalSeeds internal;
  int drawn_seed = -1;
  if (internal_kind(pick.kind)) {
    // One of the ideal sphere's paths, each with probability 1 / count (u rescaled again).
    internal = internal_seeds(*pick.object, m_eye, vec_cast<double>(y.position),
                              pick.kind == Chain::InternalReflection ? 1 : 2);
    if (internal.count == 0) return std::nullopt;
    drawn_seed = std::min(internal.count - 1, int(u_front * internal.count));
    u_front = std::clamp(u_front * internal.count - drawn_seed, 0.0, std::nextafter(1.0, 0.0));
    p_seed = 1.0 / internal.count;
    c = place_internal_seed(*pick.object, internal, drawn_seed);
  } else {
    c = seed_chain(eye, normalize(y.position - eye), y, *pick.object, pick.kind, pick.second);
  }
  if (!c) return std::nullopt;
  const std::optional<CameraImportance::FrontPlaneDraw> draw =
      m_camera.draw_front_point(vec_cast<float>(c->chain[0].position()), {u_front, u.y});
  if (!draw ||
      !finish_chain(draw->point, normalize(vec_cast<float>(c->chain[0].position()) - draw->point), nullptr, y, *c))
    return std::nullopt;
  const Vec3d x = c->chain[0].position();
  if (drawn_seed >= 0 && nearest_internal_seed(internal, x) != drawn_seed) return std::nullopt;
  HighlightJoin join;
  join.request = {.point = vec_cast<float>(x),
                  .wavelength_nm = wavelength_nm,
                  .front_point = draw->point,
                  .front_pdf_per_mm2 = draw->pdf_per_mm2};
  join.radiance = c->le * c->throughput;
  join.d = c->d, join.p_lobes = c->p_lobes;
  join.r2 = length_squared(x - vec_cast<double>(draw->point));
  join.p_manifold = double(y.pdf) * rate * pick.probability * p_seed;
  return join;
}

void ManifoldJoins::splat_highlight(const HighlightJoin& join, const std::optional<CameraConnection>& connection,
                                    std::vector<FilmSplat>* splats) {
  if (!connection) return;
  // The camera's s = 0 density over this one's (header): p_camera cos θ_p / pdf_p is the
  // connection's pdf_direction, and this one's density per unit area of y is pdf_y P_c.
  const double ratio = connection->pdf_direction * join.p_lobes * join.d / join.p_manifold;
  const double w = 1.0 / (1.0 + ratio * ratio);
  const Rgb value = join.radiance * float(join.d * join.r2 * connection->weight / join.p_manifold * w);
  if (is_finite(value)) splats->push_back({connection->raster, value});
}

double ManifoldJoins::highlight_chain_probability(const LightOrigin& y, const SpecularObject& object,
                                                  const SpecularObject* second, Chain kind) const {
  double total = pairs_total(y);
  for (const SpecularObject& o : m_objects)
    for (const Chain k : kSingleObjectChains) total += highlight_chain_weight(y, o, k);
  if (!(total > 0)) return 0.0;
  if (kind != Chain::TwoReflections) return highlight_chain_weight(y, object, kind) / total;
  if (!second || second == &object) return 0.0;
  return sphere_solid_angle(vec_cast<double>(y.position), second->centre, second->radius) *
         pair_weight(object, *second) / total;
}

double ManifoldJoins::camera_weight(Vec3f z0, Chain kind, std::span<const uint32_t> instances, std::span<const Vec3f> x,
                                    const LightOrigin& y, double wavelength_nm) const {
  if (y.punctual || !(y.pdf > 0) || x.empty() || instances.size() != x.size()) return 1.0;
  const SpecularObject* object = object_of(instances[0]);
  const SpecularObject* second = kind == Chain::TwoReflections ? object_of(instances[1]) : nullptr;
  if (!object || (kind == Chain::TwoReflections && !second)) return 1.0;
  const double p_chain = highlight_rate(y) * highlight_chain_probability(y, *object, second, kind);
  if (!(p_chain > 0)) return 1.0;
  std::optional<Caustic> c;
  double p_seed = 1;
  if (internal_kind(kind)) {
    // The one seed that can make this chain: the nearest to its entry point.
    const InternalSeeds seeds =
        internal_seeds(*object, m_eye, vec_cast<double>(y.position), kind == Chain::InternalReflection ? 1 : 2);
    if (seeds.count == 0) return 1.0;
    const int nearest = nearest_internal_seed(seeds, vec_cast<double>(x[0]));
    c = place_internal_seed(*object, seeds, nearest);
    p_seed = 1.0 / seeds.count;
  } else {
    const Vec3f eye = vec_cast<float>(m_eye);
    c = seed_chain(eye, normalize(y.position - eye), y, *object, kind, second);
  }
  if (!c) return 1.0;
  const double pdf_p = m_camera.front_point_pdf(vec_cast<float>(c->chain[0].position()), z0);
  if (!(pdf_p > 0) || !finish_chain(z0, normalize(vec_cast<float>(c->chain[0].position()) - z0), nullptr, y, *c) ||
      size_t(c->vertices) != x.size())
    return 1.0;
  for (size_t i = 0; i < x.size(); ++i) {
    const SpecularObject& on = i == 1 && second ? *second : *object;
    if (!(length(c->chain[i].position() - vec_cast<double>(x[i])) < kSamePointTolerance * on.radius)) return 1.0;
  }
  const std::optional<CameraConnection> connection =
      m_camera.connect_through(vec_cast<float>(c->chain[0].position()), z0, pdf_p, wavelength_nm);
  if (!connection) return 1.0;
  const double ratio = connection->pdf_direction * c->p_lobes * c->d / (double(y.pdf) * p_chain * p_seed);
  return ratio * ratio / (1.0 + ratio * ratio);
}

ManifoldJoins::InternalSeeds ManifoldJoins::internal_seeds(const SpecularObject& object, Vec3d eye, Vec3d y,
                                                           int reflections) const {
  InternalSeeds out;
  out.vertices = reflections + 2;
  if (!object.refracts || !(object.ior > 0) || reflections < 1 || reflections + 2 > kMaxChainVertices) return out;
  const double radius = object.radius, ior = object.ior;
  // The plane of the eye, y and the centre: a toward the eye, b toward y across it.
  const Vec3d e = eye - object.centre, to_y = y - object.centre;
  const double eye_distance = length(e);
  if (!(eye_distance > radius)) return out;
  const Vec3d a = e / eye_distance;
  Vec3d across = to_y - a * dot(to_y, a);
  if (!(length(across) > 1e-9 * (length(to_y) + radius)))
    across = cross(a, std::abs(a.x) < 0.9 ? Vec3d{1, 0, 0} : Vec3d{0, 1, 0});
  const Vec3d b = normalize(across);
  // In the plane's coordinates (centre at the origin): the eye at (eye_distance, 0), y at yp.
  const Vec3d eye_p{eye_distance, 0, 0}, yp{dot(to_y, a), dot(to_y, b), 0};
  // The path entering at angle phi: its points (in, reflections, out) and the exit's miss of
  // y (the cross product of the exit direction and the way to y; NaN where the exit leaves
  // away from y).
  struct Trace {
    std::array<Vec3d, kMaxChainVertices> points;
    double miss = std::numeric_limits<double>::quiet_NaN();
  };
  const auto trace = [&](Vec3d entry) {
    Trace t;
    Vec3d point = entry;
    Vec3d d = refract_direction(normalize(point - eye_p), point / radius, 1.0, ior);
    t.points[0] = point;
    for (int j = 0; j <= reflections; ++j) {
      point = point + d * (-2 * dot(point, d));  // the chord to the sphere's far side
      t.points[size_t(j + 1)] = point;
      if (j < reflections) d = d - (point / radius) * (2 * dot(d, point / radius));
    }
    const Vec3d out = refract_direction(d, -(point / radius), ior, 1.0), to_target = yp - point;
    if (dot(out, to_target) > 0) t.miss = out.x * to_target.y - out.y * to_target.x;
    return t;
  };
  // The entry points the eye sees: cos phi > radius / eye_distance. Roots of the miss by
  // sign changes over a scan (its points stepped by a rotation, without trigonometry), each
  // refined by false position (Illinois) along the arc between two scan points; Newton's
  // method on the mesh then finishes what a seed leaves.
  constexpr int kScan = 16, kRefinements = 6;
  const double phi_max = std::acos(radius / eye_distance), step = 2 * phi_max / (kScan + 1);
  const double step_cos = std::cos(step), step_sin = std::sin(step);
  Vec3d entry{radius * std::cos(-phi_max + 0.5 * step), radius * std::sin(-phi_max + 0.5 * step), 0};
  Vec3d previous_entry = entry;
  double previous_miss = std::numeric_limits<double>::quiet_NaN();
  const auto on_arc = [&](Vec3d p, Vec3d q, double w) { return normalize(p * (1 - w) + q * w) * radius; };
  for (int i = 0; i <= kScan && out.count < int(out.points.size()); ++i) {
    const double miss = trace(entry).miss;
    if (std::isfinite(miss) && std::isfinite(previous_miss) && (miss > 0) != (previous_miss > 0)) {
      Vec3d lo = previous_entry, hi = entry;
      double lo_miss = previous_miss, hi_miss = miss;
      Vec3d root = on_arc(lo, hi, 0.5);
      for (int k = 0; k < kRefinements; ++k) {
        root = on_arc(lo, hi, std::clamp(lo_miss / (lo_miss - hi_miss), 0.01, 0.99));
        const double m = trace(root).miss;
        if (!std::isfinite(m)) break;
        if ((m > 0) == (lo_miss > 0)) {
          lo = root, lo_miss = m, hi_miss *= 0.5;
        } else {
          hi = root, hi_miss = m, lo_miss *= 0.5;
        }
      }
      const Trace t = trace(root);
      for (int j = 0; j < out.vertices; ++j)
        out.points[size_t(out.count)][size_t(j)] =
            object.centre + a * t.points[size_t(j)].x + b * t.points[size_t(j)].y;
      ++out.count;
    }
    previous_entry = entry, previous_miss = miss;
    entry = {entry.x * step_cos - entry.y * step_sin, entry.x * step_sin + entry.y * step_cos, 0};
  }
  return out;
}

std::optional<ManifoldJoins::Caustic> ManifoldJoins::place_internal_seed(const SpecularObject& object,
                                                                         const InternalSeeds& seeds, int index) const {
  Caustic c;
  c.vertices = seeds.vertices;
  for (int j = 0; j < c.vertices; ++j) {
    const std::optional<Hit> hit =
        surface_along(object, normalize(seeds.points[size_t(index)][size_t(j)] - object.centre));
    if (!hit) return std::nullopt;
    const bool first = j == 0, last = j == c.vertices - 1;
    c.chain[j] =
        chain_vertex_at(m_accel.scene(), *hit, first ? 1.0 : object.ior, last ? 1.0 : object.ior, !first && !last);
  }
  return c;
}

int ManifoldJoins::nearest_internal_seed(const InternalSeeds& seeds, Vec3d x0) {
  int nearest = 0;
  for (int r = 1; r < seeds.count; ++r)
    if (length_squared(seeds.points[size_t(r)][0] - x0) < length_squared(seeds.points[size_t(nearest)][0] - x0))
      nearest = r;
  return nearest;
}

std::optional<ManifoldJoins::Caustic> ManifoldJoins::seed_chain(Vec3f eye, Vec3f eye_normal, const LightOrigin& y,
                                                                const SpecularObject& object, Chain kind,
                                                                const SpecularObject* second) const {
  const Vec3d zd = vec_cast<double>(eye), yd = vec_cast<double>(y.position);
  Caustic c;
  if (kind == Chain::TwoReflections) {
    if (!second) return std::nullopt;
    const std::optional<ChainVertex> on_second = reflection_seed(*second, object.centre, yd);
    if (!on_second) return std::nullopt;
    const std::optional<ChainVertex> on_first = reflection_seed(object, zd, on_second->position());
    if (!on_first) return std::nullopt;
    c.chain[0] = *on_first;
    c.chain[1] = *on_second;
    c.vertices = 2;
    return c;
  }
  // A refraction's straight seed line must cross the bounding sphere (a quick refusal, a
  // function of the eye, y and the object as the rest is).
  if (kind == Chain::Refraction) {
    const Vec3d line = yd - zd;
    const double along = std::clamp(dot(object.centre - zd, line) / dot(line, line), 0.0, 1.0);
    if (!(length(zd + line * along - object.centre) < object.radius)) return std::nullopt;
  }
  if (kind == Chain::Reflection) {
    const std::optional<ChainVertex> seed = reflection_seed(object, zd, yd);
    if (!seed) return std::nullopt;
    c.chain[0] = *seed;
    c.vertices = 1;
  } else {
    if (!object.refracts) return std::nullopt;
    // Where the straight line from the eye toward y enters the object and leaves it.
    const Vec3f toward = normalize(y.position - eye);
    const Ray3f in_ray{offset_ray_origin(eye, eye_normal, toward), toward};
    const std::optional<Hit> in = m_accel.intersect(in_ray);
    if (!in || in->instance != object.instance) return std::nullopt;
    const SurfaceInteraction si_in = m_accel.interaction(in_ray, *in);
    if (!si_in.front_face) return std::nullopt;
    const Ray3f out_ray{offset_ray_origin(si_in.position, si_in.geometric_normal, toward), toward};
    const std::optional<Hit> out = m_accel.intersect(out_ray);
    if (!out || out->instance != object.instance) return std::nullopt;
    c.chain[0] = chain_vertex_at(m_accel.scene(), *in, 1, object.ior, false);
    c.chain[1] = chain_vertex_at(m_accel.scene(), *out, object.ior, 1, false);
    c.vertices = 2;
  }
  return c;
}

bool ManifoldJoins::finish_chain(Vec3f start, Vec3f start_normal, const Vec3f* w_camera, const LightOrigin& y,
                                 Caustic& c) const {
  const Vec3d zd = vec_cast<double>(start), yd = vec_cast<double>(y.position);
  const std::span<ChainVertex> chain(c.chain, size_t(c.vertices));
  if (!solve_specular_chain(m_accel, zd, yd, chain)) return false;
  // A surface start reflects toward the chain: its first vertex on the camera's side.
  const Vec3d ng = vec_cast<double>(start_normal);
  if (w_camera && !(dot(vec_cast<double>(*w_camera), ng) * dot(chain[0].position() - zd, ng) > 0)) return false;
  // Each segment meets the next vertex first; the last one reaches y.
  c.throughput = {1, 1, 1};
  c.p_lobes = 1;
  Vec3f from = start, from_normal = start_normal;
  bool inside = false;  // the segment arriving at vertex i runs inside the glass
  for (int i = 0; i < c.vertices; ++i) {
    const ChainVertex& vertex = chain[size_t(i)];
    const SpecularObject* object = object_of(vertex.instance);
    if (!object) return false;
    const Vec3d x = vertex.position();
    const Vec3d seg = x - vec_cast<double>(from);
    const double len = length(seg);
    const Vec3f w = vec_cast<float>(seg / len);
    if (i == 0) c.w_first = w;
    const Ray3f ray{offset_ray_origin(from, from_normal, w), w};
    // From the lens, the first segment is a camera ray (accel.h's Visibility).
    const std::optional<Hit> hit =
        m_accel.intersect(ray, i == 0 && !w_camera ? Visibility::CameraRay : Visibility::Scene);
    if (!hit || hit->instance != vertex.instance ||
        !(std::abs(double(length(vec_cast<float>(x) - ray.origin)) - double(hit->t)) <
          kSamePointTolerance * object->radius))
      return false;
    const SurfaceInteraction si = m_accel.interaction(ray, *hit);
    const Framef frame = Framef::from_normal(si.shading_normal);
    const DeltaLobes lobe = delta_lobes(prepare_bsdf(m_materials.bsdf_at(si), frame.to_local(-w)), !vertex.reflect);
    if (!(lobe.probability > 0)) return false;
    c.throughput *= lobe.value;
    c.p_lobes *= double(lobe.probability);
    if (inside) {  // Beer-Lambert over the segment inside the glass
      const Rgb sigma = m_materials.absorption(si.material);
      for (int ch = 0; ch < 3; ++ch)
        if (sigma[ch] > 0) c.throughput[ch] *= std::exp(-sigma[ch] * float(len));
    }
    if (!vertex.reflect) inside = !inside;
    from = si.position, from_normal = si.geometric_normal;
  }
  const Vec3d last = chain[size_t(c.vertices - 1)].position();
  const double r = length(yd - last);
  const Vec3f w_y = vec_cast<float>((yd - last) / r);
  // The last vertex leaves toward y on the side of the normal facing its arrival (reflection),
  // or through it (refraction): offset_ray_origin picks the side w_y is on.
  c.le = m_lights.emitted_from(y, -w_y, float(r));
  if (max_component(c.le) <= 0) return false;
  if (m_accel.occluded(
          Ray3f{offset_ray_origin(from, from_normal, w_y), w_y, 0.0f, float(r) * (1.0f - kShadowRayShortening)}))
    return false;
  c.d = chain_solid_angle_per_area(zd, yd, vec_cast<double>(y.normal), chain);
  return c.d > 0 && std::isfinite(c.d);
}

std::optional<ManifoldJoins::Caustic> ManifoldJoins::trace_caustic(const SurfaceInteraction& z, Vec3f w_camera,
                                                                   const LightOrigin& y, const SpecularObject& object,
                                                                   Chain kind) const {
  std::optional<Caustic> c = seed_chain(z.position, z.geometric_normal, y, object, kind);
  if (!c || !finish_chain(z.position, z.geometric_normal, &w_camera, y, *c)) return std::nullopt;
  return c;
}

double ManifoldJoins::chain_weight(const SurfaceInteraction& z, Vec3f w_camera, const LightOrigin& y,
                                   const SpecularObject& object, Chain kind) const {
  if (kind == Chain::TwoReflections || internal_kind(kind) || (kind == Chain::Refraction && !object.refracts)) return 0;
  const Vec3d zd = vec_cast<double>(z.position), to_centre = object.centre - zd;
  const Vec3d ng = vec_cast<double>(dot(w_camera, z.geometric_normal) > 0 ? z.geometric_normal : -z.geometric_normal);
  // The chain's first vertex lies on the object and on the camera's side of z (finish_chain).
  if (dot(to_centre, ng) < -object.radius) return 0;
  if (kind == Chain::Refraction && !segment_crosses(zd, vec_cast<double>(y.position), object.centre, object.radius))
    return 0;
  return sphere_solid_angle(zd, object.centre, object.radius) * kind_share(object.refracts, kind);
}

double ManifoldJoins::highlight_chain_weight(const LightOrigin& y, const SpecularObject& object, Chain kind) const {
  const Vec3d yd = vec_cast<double>(y.position);
  if (kind == Chain::Refraction && !segment_crosses(m_eye, yd, object.centre, object.radius)) return 0;
  return sphere_solid_angle(yd, object.centre, object.radius) *
         sphere_solid_angle(m_eye, object.centre, object.radius) * kind_share(object.refracts, kind);
}

double ManifoldJoins::chain_probability(const SurfaceInteraction& z, Vec3f w_camera, const LightOrigin& y,
                                        const SpecularObject& object, Chain kind) const {
  return probability_of(object, kind,
                        [&](const SpecularObject& o, Chain k) { return chain_weight(z, w_camera, y, o, k); });
}

Rgb ManifoldJoins::join_caustics(const SurfaceInteraction& z, Vec3f w_camera, const Framef& frame, const BsdfAtWo& at,
                                 Rgb beta, const LightOrigin& y, int max_chain, float u_chain) const {
  const Rgb none{0, 0, 0};
  if (y.punctual || !(y.pdf > 0) || max_chain < 1 || m_objects.empty()) return none;
  const ChainPick pick =
      pick_chain(double(u_chain), [&](const SpecularObject& o, Chain k) { return chain_weight(z, w_camera, y, o, k); });
  if (!pick.object || (pick.kind == Chain::Refraction && max_chain < 2)) return none;
  const std::optional<Caustic> c = trace_caustic(z, w_camera, y, *pick.object, pick.kind);
  if (!c) return none;
  const Vec3f wi = frame.to_local(c->w_first);
  const BsdfEval e = eval_bsdf(at, wi);
  if (max_component(e.f) <= 0) return none;
  const double p_manifold = double(y.pdf) * pick.probability;
  const double ratio = double(e.pdf) * c->d * c->p_lobes / p_manifold;
  const double share = 1.0 / (1.0 + ratio * ratio);
  const Rgb value = beta * e.f * c->throughput * c->le * float(std::abs(double(wi.z)) * c->d / p_manifold * share);
  return is_finite(value) ? value : none;
}

double ManifoldJoins::caustic_share(const SurfaceInteraction& z, bool z_in_medium, Vec3f w_camera, double pdf_z,
                                    const LightOrigin& y, uint32_t instance, Chain kind,
                                    std::span<const Vec3f> x) const {
  const SpecularObject* object = object_of(instance);
  if (!object || z_in_medium || y.punctual || !(y.pdf > 0) || x.empty()) return 0.0;
  const double p_chain = chain_probability(z, w_camera, y, *object, kind);
  if (!(p_chain > 0)) return 0.0;
  const std::optional<Caustic> c = trace_caustic(z, w_camera, y, *object, kind);
  if (!c || size_t(c->vertices) != x.size()) return 0.0;
  for (size_t i = 0; i < x.size(); ++i)
    if (!(length(c->chain[i].position() - vec_cast<double>(x[i])) < kSamePointTolerance * object->radius)) return 0.0;
  const double ratio = pdf_z * c->d * c->p_lobes / (double(y.pdf) * p_chain);
  return 1.0 / (1.0 + ratio * ratio);
}

}  // namespace lr
