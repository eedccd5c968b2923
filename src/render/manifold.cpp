#include "render/manifold.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace lr {

namespace {

// Chains of up to this many vertices (a reflection; two refractions through one object).
constexpr int kMaxChain = 4;
constexpr int kMaxUnknowns = 2 * kMaxChain;
constexpr int kMaxIterations = 20;
constexpr int kMaxHalvings = 8;
constexpr double kResidualTolerance = 1e-9;
// A barycentric coordinate this far outside its triangle still counts as on it.
constexpr double kEdgeSlack = 1e-9;

// The constraint's value and partial derivatives at one vertex, for directions of motion of
// the vertex itself (dx, with the normal's change dn) and of its neighbours (dx only).
struct VertexTerms {
  Vec3d x, n;
  Vec3d w_start, w_end, h;
  double r_start = 0, r_end = 0;
  const ChainVertex* v = nullptr;
};

VertexTerms vertex_terms(const ChainVertex& v, Vec3d before, Vec3d after) {
  VertexTerms t;
  t.v = &v;
  t.x = v.patch.position(v.u, v.v);
  t.n = v.patch.normal(v.u, v.v);
  t.w_start = before - t.x;
  t.r_start = length(t.w_start);
  t.w_start = t.w_start / t.r_start;
  t.w_end = after - t.x;
  t.r_end = length(t.w_end);
  t.w_end = t.w_end / t.r_end;
  t.h = t.w_start * v.eta_start + t.w_end * v.eta_end;
  return t;
}

std::array<double, 2> constraint(const VertexTerms& t) {
  const Vec3d e1 = t.v->patch.e1;
  return {dot(t.h, e1) - dot(t.n, e1) * dot(t.n, t.h), dot(t.n, cross(e1, t.h))};
}

// dC for a change dh of the half vector and dn of the normal (the first-order terms of C's two
// components).
std::array<double, 2> constraint_change(const VertexTerms& t, Vec3d dh, Vec3d dn) {
  const Vec3d e1 = t.v->patch.e1;
  return {dot(dh, e1) - dot(dn, e1) * dot(t.n, t.h) - dot(t.n, e1) * (dot(dn, t.h) + dot(t.n, dh)),
          dot(dn, cross(e1, t.h)) + dot(t.n, cross(e1, dh))};
}

// The change of a unit direction w = (q - x) / r when q - x changes by d.
Vec3d direction_change(Vec3d w, double r, Vec3d d) { return (d - w * dot(w, d)) / r; }

// The vertex's own tangent moves: dx = e1 (u) or e2 (v), and the normal's change.
void own_moves(const ChainVertex& v, Vec3d n, Vec3d dx[2], Vec3d dn[2]) {
  const Vec3d n_raw = v.patch.n0 + v.patch.f1 * v.u + v.patch.f2 * v.v;
  const double len = length(n_raw);
  dx[0] = v.patch.e1, dx[1] = v.patch.e2;
  for (int k = 0; k < 2; ++k) {
    const Vec3d f = k == 0 ? v.patch.f1 : v.patch.f2;
    dn[k] = (f - n * dot(n, f)) / len;
  }
}

struct Linearised {
  int unknowns = 0;
  double c[kMaxUnknowns];                  // C
  double a[kMaxUnknowns][kMaxUnknowns];    // ∂C/∂(u_1, v_1, ...)
  double b[kMaxUnknowns][2];               // ∂C/∂(end), along two unit tangents of its plane
};

// C and its Jacobians at the chain as it is. end_tangents: null when ∂C/∂(end) is not needed.
Linearised linearise(Vec3d start, Vec3d end, std::span<const ChainVertex> chain, const Vec3d* end_tangents) {
  Linearised L;
  const int k = int(chain.size());
  L.unknowns = 2 * k;
  for (int i = 0; i < L.unknowns; ++i) {
    for (int j = 0; j < L.unknowns; ++j) L.a[i][j] = 0;
    L.b[i][0] = L.b[i][1] = 0;
  }
  std::array<Vec3d, kMaxChain + 2> x;
  x[0] = start;
  for (int i = 0; i < k; ++i) x[size_t(i + 1)] = chain[size_t(i)].patch.position(chain[size_t(i)].u, chain[size_t(i)].v);
  x[size_t(k + 1)] = end;
  for (int i = 0; i < k; ++i) {
    const ChainVertex& v = chain[size_t(i)];
    const VertexTerms t = vertex_terms(v, x[size_t(i)], x[size_t(i + 2)]);
    const std::array<double, 2> c = constraint(t);
    L.c[2 * i] = c[0], L.c[2 * i + 1] = c[1];
    // Its own motion moves both directions and the normal.
    Vec3d dx[2], dn[2];
    own_moves(v, t.n, dx, dn);
    for (int q = 0; q < 2; ++q) {
      const Vec3d dh = direction_change(t.w_start, t.r_start, -dx[q]) * v.eta_start +
                       direction_change(t.w_end, t.r_end, -dx[q]) * v.eta_end;
      const std::array<double, 2> d = constraint_change(t, dh, dn[q]);
      L.a[2 * i][2 * i + q] = d[0], L.a[2 * i + 1][2 * i + q] = d[1];
    }
    // The neighbour toward the start (a chain vertex; the start is fixed).
    if (i > 0) {
      const ChainVertex& p = chain[size_t(i - 1)];
      for (int q = 0; q < 2; ++q) {
        const Vec3d m = q == 0 ? p.patch.e1 : p.patch.e2;
        const std::array<double, 2> d = constraint_change(t, direction_change(t.w_start, t.r_start, m) * v.eta_start, {});
        L.a[2 * i][2 * (i - 1) + q] = d[0], L.a[2 * i + 1][2 * (i - 1) + q] = d[1];
      }
    }
    // The neighbour toward the end: a chain vertex, or the end itself.
    if (i + 1 < k) {
      const ChainVertex& p = chain[size_t(i + 1)];
      for (int q = 0; q < 2; ++q) {
        const Vec3d m = q == 0 ? p.patch.e1 : p.patch.e2;
        const std::array<double, 2> d = constraint_change(t, direction_change(t.w_end, t.r_end, m) * v.eta_end, {});
        L.a[2 * i][2 * (i + 1) + q] = d[0], L.a[2 * i + 1][2 * (i + 1) + q] = d[1];
      }
    } else if (end_tangents) {
      for (int q = 0; q < 2; ++q) {
        const std::array<double, 2> d =
            constraint_change(t, direction_change(t.w_end, t.r_end, end_tangents[q]) * v.eta_end, {});
        L.b[2 * i][q] = d[0], L.b[2 * i + 1][q] = d[1];
      }
    }
  }
  return L;
}

// Solves a x = rhs (n unknowns, `columns` right-hand sides) by Gaussian elimination with partial
// pivoting; false when a is singular.
bool solve_linear(int n, double a[kMaxUnknowns][kMaxUnknowns], double rhs[kMaxUnknowns][2], int columns) {
  for (int col = 0; col < n; ++col) {
    int pivot = col;
    for (int r = col + 1; r < n; ++r)
      if (std::abs(a[r][col]) > std::abs(a[pivot][col])) pivot = r;
    if (!(std::abs(a[pivot][col]) > 0)) return false;
    if (pivot != col) {
      for (int j = 0; j < n; ++j) std::swap(a[col][j], a[pivot][j]);
      for (int j = 0; j < columns; ++j) std::swap(rhs[col][j], rhs[pivot][j]);
    }
    for (int r = col + 1; r < n; ++r) {
      const double f = a[r][col] / a[col][col];
      for (int j = col; j < n; ++j) a[r][j] -= f * a[col][j];
      for (int j = 0; j < columns; ++j) rhs[r][j] -= f * rhs[col][j];
    }
  }
  for (int col = n - 1; col >= 0; --col)
    for (int j = 0; j < columns; ++j) {
      double s = rhs[col][j];
      for (int k = col + 1; k < n; ++k) s -= a[col][k] * rhs[k][j];
      rhs[col][j] = s / a[col][col];
    }
  return true;
}

bool on_triangle(double u, double v) { return u >= -kEdgeSlack && v >= -kEdgeSlack && u + v <= 1 + kEdgeSlack; }

// Puts a vertex whose (u, v) left its triangle back on its mesh: a ray along the normal at
// the point on the triangle's plane, from `reach` above it to `reach` below, must meet the
// same mesh placement. False when it does not.
bool reproject(const Accel& accel, ChainVertex& v, double reach) {
  const Vec3d x = v.patch.position(v.u, v.v), n = v.patch.normal(v.u, v.v);
  const Ray3f ray{vec_cast<float>(x + n * reach), vec_cast<float>(-n), 0.0f, float(2 * reach)};
  const std::optional<Hit> hit = accel.intersect(ray);
  if (!hit || hit->instance != v.instance) return false;
  v.triangle = hit->triangle;
  v.patch = shading_patch(accel.scene(), v.instance, v.triangle);
  // The hit's barycentrics, refined to double on the new plane (the same point within float).
  const Vec3d p = vec_cast<double>(ray.origin) + vec_cast<double>(ray.direction) * double(hit->t);
  const Vec3d e1 = v.patch.e1, e2 = v.patch.e2, d = p - v.patch.p0;
  const double a11 = dot(e1, e1), a12 = dot(e1, e2), a22 = dot(e2, e2), det = a11 * a22 - a12 * a12;
  if (!(std::abs(det) > 0)) return false;
  v.u = (a22 * dot(d, e1) - a12 * dot(d, e2)) / det;
  v.v = (a11 * dot(d, e2) - a12 * dot(d, e1)) / det;
  return true;
}

// Which side of the geometric normal each of the vertex's directions is on (+1 / -1), and
// whether the shading normal agrees.
struct Sides {
  int start = 0, end = 0;
  bool shading_agrees = false;
};
Sides sides_of(const ChainVertex& v, Vec3d before, Vec3d after) {
  const Vec3d x = v.patch.position(v.u, v.v), ng = v.patch.geometric_normal(), n = v.patch.normal(v.u, v.v);
  const Vec3d a = before - x, b = after - x;
  Sides s;
  s.start = dot(a, ng) > 0 ? 1 : -1;
  s.end = dot(b, ng) > 0 ? 1 : -1;
  s.shading_agrees = (dot(a, n) > 0 ? 1 : -1) * (dot(n, ng) > 0 ? 1 : -1) == s.start &&
                     (dot(b, n) > 0 ? 1 : -1) * (dot(n, ng) > 0 ? 1 : -1) == s.end;
  return s;
}

double residual_of(Vec3d start, Vec3d end, std::span<const ChainVertex> chain) {
  double worst = 0;
  Vec3d before = start;
  for (size_t i = 0; i < chain.size(); ++i) {
    const Vec3d after = i + 1 < chain.size() ? chain[i + 1].position() : end;
    const VertexTerms t = vertex_terms(chain[i], before, after);
    const double h_len = length(t.h);
    if (!(h_len > 0)) return 1.0;
    worst = std::max(worst, length(t.h - t.n * dot(t.n, t.h)) / h_len);
    before = t.x;
  }
  return worst;
}

}  // namespace

ShadingPatch shading_patch(const Scene& scene, uint32_t instance, uint32_t triangle) {
  const MeshInstance& inst = scene.instances[instance];
  const Mesh& mesh = scene.meshes[size_t(inst.mesh)];
  const uint32_t* tri = &mesh.indices[size_t(triangle) * 3];
  Vec3d p[3], n[3];
  for (int k = 0; k < 3; ++k) p[k] = inst.world_from_object.apply_point(vec_cast<double>(mesh.positions[tri[k]]));
  ShadingPatch s;
  s.p0 = p[0], s.e1 = p[1] - p[0], s.e2 = p[2] - p[0];
  if (mesh.normals.empty()) {
    s.n0 = s.geometric_normal();
    s.f1 = s.f2 = {0, 0, 0};
    return s;
  }
  const Mat4 object_from_world = inverse_affine(inst.world_from_object);
  for (int k = 0; k < 3; ++k) n[k] = object_from_world.apply_normal_with_inverse(vec_cast<double>(mesh.normals[tri[k]]));
  s.n0 = n[0], s.f1 = n[1] - n[0], s.f2 = n[2] - n[0];
  return s;
}

Vec3d ChainVertex::position() const { return patch.position(u, v); }

ChainVertex chain_vertex_at(const Scene& scene, const Hit& hit, double eta_start, double eta_end, bool reflect) {
  ChainVertex v;
  v.instance = hit.instance;
  v.triangle = hit.triangle;
  v.u = hit.barycentric.x;
  v.v = hit.barycentric.y;
  v.eta_start = eta_start;
  v.eta_end = eta_end;
  v.reflect = reflect;
  v.patch = shading_patch(scene, hit.instance, hit.triangle);
  return v;
}

double chain_residual(Vec3d start, Vec3d end, std::span<const ChainVertex> chain) {
  return residual_of(start, end, chain);
}

bool solve_specular_chain(const Accel& accel, Vec3d start, Vec3d end, std::span<ChainVertex> chain) {
  const int k = int(chain.size());
  if (k < 1 || k > kMaxChain) return false;
  auto neighbours = [&](const std::span<ChainVertex> c, int i, Vec3d* before, Vec3d* after) {
    *before = i > 0 ? c[size_t(i - 1)].position() : start;
    *after = i + 1 < k ? c[size_t(i + 1)].position() : end;
  };
  std::array<Sides, kMaxChain> seed_sides;
  for (int i = 0; i < k; ++i) {
    Vec3d before, after;
    neighbours(chain, i, &before, &after);
    seed_sides[size_t(i)] = sides_of(chain[size_t(i)], before, after);
  }
  double residual = residual_of(start, end, chain);
  std::array<ChainVertex, kMaxChain> trial;
  for (int iteration = 0; iteration < kMaxIterations && !(residual < kResidualTolerance); ++iteration) {
    Linearised L = linearise(start, end, chain, nullptr);
    double step[kMaxUnknowns][2];
    for (int i = 0; i < L.unknowns; ++i) step[i][0] = -L.c[i];
    if (!solve_linear(L.unknowns, L.a, step, 1)) return false;
    bool improved = false;
    for (double scale = 1; !improved && scale > std::ldexp(1.0, -kMaxHalvings); scale *= 0.5) {
      bool placed = true;
      for (int i = 0; i < k && placed; ++i) {
        ChainVertex& t = trial[size_t(i)];
        t = chain[size_t(i)];
        const Vec3d from = t.position();
        t.u += scale * step[2 * i][0];
        t.v += scale * step[2 * i + 1][0];
        if (!on_triangle(t.u, t.v)) placed = reproject(accel, t, 2 * length(t.position() - from) + 1e-6);
      }
      if (!placed) continue;
      const std::span<const ChainVertex> trial_chain(trial.data(), size_t(k));
      const double r = residual_of(start, end, trial_chain);
      if (r < residual) {
        std::copy(trial.begin(), trial.begin() + k, chain.begin());
        residual = r;
        improved = true;
      }
    }
    if (!improved) return false;
  }
  if (!(residual < kResidualTolerance)) return false;
  for (int i = 0; i < k; ++i) {
    Vec3d before, after;
    neighbours(chain, i, &before, &after);
    const ChainVertex& v = chain[size_t(i)];
    const Sides s = sides_of(v, before, after);
    const Sides& seed = seed_sides[size_t(i)];
    if (!on_triangle(v.u, v.v) || !s.shading_agrees) return false;
    // A reflection may end on either side of its seed's plane (a seed beyond the horizon of
    // a point near a convex mirror: the answer faces both ends, the seed did not); a
    // refraction keeps its seed's sides, which the straight seed line set.
    if (v.reflect ? s.start != s.end : s.start == s.end || s.start != seed.start || s.end != seed.end) return false;
  }
  return true;
}

double chain_solid_angle_per_area(Vec3d start, Vec3d end, Vec3d end_normal, std::span<const ChainVertex> chain) {
  const int k = int(chain.size());
  if (k < 1 || k > kMaxChain) return 0;
  // Two unit tangents of the end's plane.
  const Vec3d nz = normalize(end_normal);
  const Vec3d helper = std::abs(nz.x) < 0.9 ? Vec3d{1, 0, 0} : Vec3d{0, 1, 0};
  const Vec3d t1 = normalize(cross(nz, helper));
  const Vec3d tangents[2] = {t1, cross(nz, t1)};
  Linearised L = linearise(start, end, chain, tangents);
  // dx / d(end) = -A^-1 B.
  double dx[kMaxUnknowns][2];
  for (int i = 0; i < L.unknowns; ++i) dx[i][0] = -L.b[i][0], dx[i][1] = -L.b[i][1];
  if (!solve_linear(L.unknowns, L.a, dx, 2)) return 0;
  // The first direction ω = (x_1 - start) / r changes by (dx_1 - ω (ω.dx_1)) / r; its
  // components on two unit vectors normal to ω measure solid angle.
  const ChainVertex& v1 = chain[0];
  const Vec3d to_first = v1.position() - start;
  const double r = length(to_first);
  const Vec3d w = to_first / r;
  const Vec3d h2 = std::abs(w.x) < 0.9 ? Vec3d{1, 0, 0} : Vec3d{0, 1, 0};
  const Vec3d a1 = normalize(cross(w, h2)), a2 = cross(w, a1);
  double m[2][2];
  for (int q = 0; q < 2; ++q) {
    const Vec3d move = v1.patch.e1 * dx[0][q] + v1.patch.e2 * dx[1][q];
    m[0][q] = dot(a1, move) / r;
    m[1][q] = dot(a2, move) / r;
  }
  return std::abs(m[0][0] * m[1][1] - m[0][1] * m[1][0]);
}

}  // namespace lr
