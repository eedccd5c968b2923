// One lens surface's shape: the intersection, normal and sag that the scalar tracer, the
// 64-ray batch tracer (lens_system.cpp), the file checks and the drawings share, so that
// none of them knows how a shape is made.
//
// Vertex frame: the lens frame of lens_system.h shifted so that the surface's vertex is the
// origin; +z toward the scene. A file radius R > 0 puts the centre of curvature toward the
// film, at z = -R. The sag s(h) is the surface's axial displacement toward the film at
// height h from the axis, so the surface is the set z = -s(sqrt(x^2 + y^2)).
//
// The intersection functions are inline and branch-free per ray (no early exits), so that
// the batch tracer can call them on every lane and the compiler vectorises across rays;
// the scalar tracer calls the same functions, so both agree.
#pragma once
#include <algorithm>
#include <cmath>

namespace lr {

enum class SurfaceKind : unsigned char {
  Flat,    // the plane z = 0 (stops, plates)
  Sphere,  // radius R
};

struct SurfaceShape {
  SurfaceKind kind = SurfaceKind::Flat;
  double radius_mm = 0;        // signed file radius; 0 when flat
  double curvature_per_mm = 0; // 1 / R; 0 when flat

  // A sphere of file radius R; R = 0 is the flat surface (the pbrt files' convention).
  static SurfaceShape from_radius(double radius_mm);

  // s(h): displacement toward the film at height h, for |h| within the surface (|h| <= |R|
  // on a sphere; beyond that, the rim's value).
  double sag_toward_film_mm(double height_mm) const;

  // Whether a crossing at vertex-relative height z lies on the part of the surface that
  // holds the vertex (a sphere's hemisphere through the vertex, (z + R) R > 0), which
  // rejects steep rays that cross the sphere on its far side. A NaN height passes: the
  // tracers reject NaN crossings by their ray parameter.
  bool on_vertex_side(double z_mm) const { return kind == SurfaceKind::Flat || !(radius_mm * (z_mm + radius_mm) <= 0); }
};

// A ray's crossing of a surface: ray parameter t (the ray is origin + t direction) and
// whether the equation has a real solution. t may still be <= 0 or NaN (tangent rays), and
// the crossing may be on the far side of the surface (SurfaceShape::on_vertex_side): the
// tracers check both.
struct SurfaceCrossing {
  double t;
  bool real;
};

// Sphere through the vertex, ray (x, y, z) + t (ux, uy, uz) in the vertex frame, unit
// direction. Relative to the vertex the quadratic t^2 + 2 b t + c = 0 has
//   b = o.d + R u_z,  c = |o|^2 + 2 R o_z
// with no |o - centre|^2 - R^2 cancellation, so nearly flat surfaces (R = 50000 mm) stay
// exact. NearRoot picks the cap through the vertex: toward the scene (u_z > 0) a surface
// with R > 0 (centre toward the film) is met at the far root and one with R < 0 at the near
// root; toward the film the reverse (sphere_near_root). Each root is taken in the form
// without cancellation, -b - sqrt(b^2 - c) or c / (sqrt(b^2 - c) - b), with one division.
template <bool NearRoot>
inline SurfaceCrossing intersect_sphere(double radius_mm, double x, double y, double z, double ux, double uy, double uz) {
  const double b = x * ux + y * uy + z * uz + radius_mm * uz;
  const double c = x * x + y * y + z * z + 2.0 * radius_mm * z;
  const double disc = b * b - c;
  const double root = std::sqrt(std::max(disc, 0.0));
  const bool direct = NearRoot ? (b > 0) : (b < 0);
  const double num = direct ? (NearRoot ? -b - root : root - b) : c;
  const double den = direct ? 1.0 : (NearRoot ? root - b : -b - root);
  return {num / den, disc >= 0};
}

// Which root of intersect_sphere holds the cap through the vertex, for a ray travelling
// toward the scene (+z) or toward the film.
inline bool sphere_near_root(double radius_mm, bool toward_scene) { return toward_scene ? radius_mm < 0 : radius_mm > 0; }

// The plane z = 0.
inline SurfaceCrossing intersect_flat(double z, double uz) { return {-z / uz, true}; }

// Unit normal at a point (x, y, z) of the surface (vertex frame), facing +z (the scene) on
// the side that holds the vertex: (p - centre) / R for a sphere.
struct SurfaceNormal {
  double x, y, z;
};
inline SurfaceNormal sphere_normal(double inv_radius_mm, double radius_mm, double x, double y, double z) {
  return {x * inv_radius_mm, y * inv_radius_mm, (z + radius_mm) * inv_radius_mm};
}

}  // namespace lr
