// Small fixed-size vectors for the lens (double, millimetres) and the scene (float, metres).
#pragma once
#include <algorithm>
#include <cmath>

namespace lr {

template <class T>
struct Vec2 {
  T x{}, y{};
  constexpr T operator[](int i) const { return i == 0 ? x : y; }
  constexpr T& operator[](int i) { return i == 0 ? x : y; }
};
template <class T> constexpr Vec2<T> operator+(Vec2<T> a, Vec2<T> b) { return {a.x + b.x, a.y + b.y}; }
template <class T> constexpr Vec2<T> operator-(Vec2<T> a, Vec2<T> b) { return {a.x - b.x, a.y - b.y}; }
template <class T> constexpr Vec2<T> operator*(Vec2<T> a, T s) { return {a.x * s, a.y * s}; }
template <class T> constexpr Vec2<T> operator*(T s, Vec2<T> a) { return {a.x * s, a.y * s}; }

template <class T>
struct Vec3 {
  T x{}, y{}, z{};
  constexpr T operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
  constexpr T& operator[](int i) { return i == 0 ? x : (i == 1 ? y : z); }
  constexpr Vec3& operator+=(Vec3 b) { x += b.x; y += b.y; z += b.z; return *this; }
  constexpr Vec3& operator-=(Vec3 b) { x -= b.x; y -= b.y; z -= b.z; return *this; }
  constexpr Vec3& operator*=(T s) { x *= s; y *= s; z *= s; return *this; }
  constexpr Vec3& operator*=(Vec3 b) { x *= b.x; y *= b.y; z *= b.z; return *this; }
  constexpr Vec3& operator/=(T s) { return *this *= T(1) / s; }
  constexpr bool operator==(const Vec3&) const = default;
};
template <class T> constexpr Vec3<T> operator+(Vec3<T> a, Vec3<T> b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
template <class T> constexpr Vec3<T> operator-(Vec3<T> a, Vec3<T> b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
template <class T> constexpr Vec3<T> operator-(Vec3<T> a) { return {-a.x, -a.y, -a.z}; }
template <class T> constexpr Vec3<T> operator*(Vec3<T> a, Vec3<T> b) { return {a.x * b.x, a.y * b.y, a.z * b.z}; }
template <class T> constexpr Vec3<T> operator*(Vec3<T> a, T s) { return {a.x * s, a.y * s, a.z * s}; }
template <class T> constexpr Vec3<T> operator*(T s, Vec3<T> a) { return {a.x * s, a.y * s, a.z * s}; }
template <class T> constexpr Vec3<T> operator/(Vec3<T> a, T s) { return a * (T(1) / s); }
template <class T> constexpr Vec3<T> operator/(Vec3<T> a, Vec3<T> b) { return {a.x / b.x, a.y / b.y, a.z / b.z}; }

template <class T> constexpr T dot(Vec3<T> a, Vec3<T> b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
template <class T> constexpr Vec3<T> cross(Vec3<T> a, Vec3<T> b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
template <class T> inline T length_squared(Vec3<T> a) { return dot(a, a); }
template <class T> inline T length(Vec3<T> a) { return std::sqrt(dot(a, a)); }
template <class T> inline Vec3<T> normalize(Vec3<T> a) { return a / length(a); }
template <class T> inline T max_component(Vec3<T> a) { return std::max({a.x, a.y, a.z}); }
template <class T> inline Vec3<T> min(Vec3<T> a, Vec3<T> b) { return {std::min(a.x, b.x), std::min(a.y, b.y), std::min(a.z, b.z)}; }
template <class T> inline Vec3<T> max(Vec3<T> a, Vec3<T> b) { return {std::max(a.x, b.x), std::max(a.y, b.y), std::max(a.z, b.z)}; }
template <class T> inline bool is_finite(Vec3<T> a) { return std::isfinite(a.x) && std::isfinite(a.y) && std::isfinite(a.z); }
template <class U, class T> constexpr Vec3<U> vec_cast(Vec3<T> a) { return {U(a.x), U(a.y), U(a.z)}; }

using Vec2f = Vec2<float>;
using Vec2d = Vec2<double>;
using Vec3f = Vec3<float>;
using Vec3d = Vec3<double>;
// Linear RGB radiance / reflectance.
using Rgb = Vec3f;

// Orthonormal frame around a unit normal (Duff et al. 2017, "Building an orthonormal basis, revisited").
template <class T>
struct Frame {
  Vec3<T> s, t, n;
  static Frame from_normal(Vec3<T> n) {
    const T sign = std::copysign(T(1), n.z);
    const T a = T(-1) / (sign + n.z);
    const T b = n.x * n.y * a;
    return {{T(1) + sign * n.x * n.x * a, sign * b, -sign * n.x}, {b, sign + n.y * n.y * a, -n.y}, n};
  }
  Vec3<T> to_local(Vec3<T> v) const { return {dot(v, s), dot(v, t), dot(v, n)}; }
  Vec3<T> to_world(Vec3<T> v) const { return s * v.x + t * v.y + n * v.z; }
};
using Framef = Frame<float>;

}  // namespace lr
