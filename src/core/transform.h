// Affine transforms as row-major 4x4 matrices (glTF node matrices, camera placement).
#pragma once
#include <array>

#include "core/vec.h"

namespace lr {

struct Mat4 {
  // m[row][col]; points are column vectors: p' = M p.
  std::array<std::array<double, 4>, 4> m{{{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}}};

  static Mat4 identity() { return {}; }
  static Mat4 translate(Vec3d t);
  static Mat4 scale(Vec3d s);
  // Unit quaternion (x, y, z, w) as glTF stores it.
  static Mat4 rotate_quaternion(double x, double y, double z, double w);
  // glTF's column-major 16 numbers.
  static Mat4 from_column_major(const double* v);
  // Camera-to-world frame for a camera at `from` looking at `at` (camera looks down -Z, +Y up).
  static Mat4 look_at(Vec3d from, Vec3d at, Vec3d up);

  Vec3d apply_point(Vec3d p) const;
  Vec3d apply_vector(Vec3d v) const;
  // Normals transform with the inverse transpose; pass the inverse of this matrix.
  Vec3d apply_normal_with_inverse(Vec3d n) const;
  double determinant3x3() const;
  bool is_finite() const;
};
Mat4 operator*(const Mat4& a, const Mat4& b);
// Inverse of an affine matrix (last row 0 0 0 1). Precondition: invertible.
Mat4 inverse_affine(const Mat4& a);

}  // namespace lr
