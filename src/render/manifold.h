// Specular chains between two fixed points (manifold next-event estimation: Hanika, Droske,
// Fascione 2015; the constraints and the generalised geometry term of Jakob and Marschner
// 2012, "Manifold exploration", §4-5; docs/light-transport.md).
//
// A chain start = x_0 -> x_1 ... x_k -> x_{k+1} = end, each x_i on a triangle mesh with
// interpolated shading normals, is specular where at every x_i the generalised half vector
//   h_i = η_start w_start + η_end w_end,   w_start = (x_{i-1} - x_i) / |.|, w_end = (x_{i+1} - x_i) / |.|,
// is parallel to the shading normal n(x_i) (η: the refractive index on each side; equal for a
// reflection, where h is the half vector, and for a refraction this is Snell's law,
// η_a sin θ_a = η_b sin θ_b, with the two directions on opposite sides). Each vertex moves on
// its triangle's plane, x(u, v) = p0 + u e1 + v e2, with the normal interpolated as Accel
// interpolates it, ñ(u, v) = n0 + u f1 + v f2, n = ñ / |ñ|; the two constraint components are
// the tangential part of h in the frame (e1 - n (n.e1), n x e1):
//   C_i = (h.e1 - (n.e1)(n.h),  n.(e1 x h)),
// zero exactly where h is parallel to n. Newton's method on C(u_1, v_1, ... u_k, v_k) = 0
// with the analytic Jacobian (block tridiagonal: C_i depends on x_{i-1}, x_i, x_{i+1});
// a vertex that leaves its triangle is put back on the mesh by a short ray cast along its
// normal, and a step that does not lower the residual is halved.
#pragma once
#include <cstdint>
#include <span>

#include "core/vec.h"
#include "scene/accel.h"
#include "scene/scene.h"

namespace lr {

// One triangle of a mesh placement in world space (double): its plane and its linearly
// interpolated, unnormalised shading normal (the geometric normal where the mesh has no normals).
struct ShadingPatch {
  Vec3d p0, e1, e2;
  Vec3d n0, f1, f2;
  Vec3d position(double u, double v) const { return p0 + e1 * u + e2 * v; }
  Vec3d normal(double u, double v) const { return normalize(n0 + f1 * u + f2 * v); }
  Vec3d geometric_normal() const { return normalize(cross(e1, e2)); }
};
ShadingPatch shading_patch(const Scene& scene, uint32_t instance, uint32_t triangle);

// A vertex of a specular chain: where it lies (triangle and Embree's barycentrics u, v) and
// the refractive indices of the media on the side toward the chain's start and toward its end.
struct ChainVertex {
  uint32_t instance = 0, triangle = 0;
  double u = 0, v = 0;
  double eta_start = 1, eta_end = 1;
  bool reflect = true;  // both neighbours on one side (else a refraction: opposite sides)
  Vec3d position() const;  // set by solve_specular_chain, with the patch
  ShadingPatch patch;
};

// Sets vertex.patch, position and the barycentrics from an Embree hit.
ChainVertex chain_vertex_at(const Scene& scene, const Hit& hit, double eta_start, double eta_end, bool reflect);

// The largest sine of the angle between h_i and n(x_i) over the chain.
double chain_residual(Vec3d start, Vec3d end, std::span<const ChainVertex> chain);

// Newton's method from the chain as given (the seed) to a specular chain between start and
// end. True when it converged (residual below 1e-9) with a reflection's two directions on
// one side of both its geometric and its shading normal, and a refraction's on opposite
// sides, each on the side it started on.
bool solve_specular_chain(const Accel& accel, Vec3d start, Vec3d end, std::span<ChainVertex> chain);

// The generalised geometry term in solid-angle form: dω / dA_end, the solid angle swept by the
// chain's first direction at `start` (toward x_1) per unit area that `end` sweeps on the plane
// normal to end_normal, the chain kept specular (start fixed). From the implicit function
// theorem on C(x_1..x_k; end) = 0: dx / d(end) = -(∂C/∂x)^-1 ∂C/∂(end) (Jakob and Marschner 2012,
// §4.3). For a plane mirror it is |cos θ_end| / (r_1 + r_2)^2, the unfolded straight line's.
double chain_solid_angle_per_area(Vec3d start, Vec3d end, Vec3d end_normal, std::span<const ChainVertex> chain);

}  // namespace lr
