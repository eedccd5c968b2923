// Warps from the unit square and piecewise-constant distributions.
#pragma once
#include <span>
#include <vector>

#include "core/vec.h"

namespace lr {

// Shirley & Chiu 1997 concentric map: unit square -> unit disk, area preserving,
// low distortion (keeps the stratification of low-discrepancy points).
Vec2d concentric_sample_disk(Vec2d u);
// Exact inverse of concentric_sample_disk on the closed unit disk.
Vec2d inverse_concentric_sample_disk(Vec2d p);

// Cosine-weighted hemisphere around +z (Malley's method); pdf = cos(theta) / pi.
Vec3f cosine_sample_hemisphere(Vec2f u);
inline float cosine_hemisphere_pdf(float cos_theta) { return cos_theta * 0.318309886f; }
Vec3f uniform_sample_sphere(Vec2f u);
// Uniform point on a triangle as barycentrics (b1, b2); b0 = 1 - b1 - b2.
Vec2f uniform_sample_triangle(Vec2f u);

// Power heuristic with beta = 2 (Veach 1997, eq. 9.13).
inline float power_heuristic(float pdf_a, float pdf_b) {
  const float a2 = pdf_a * pdf_a;
  const float b2 = pdf_b * pdf_b;
  return a2 + b2 > 0 ? a2 / (a2 + b2) : 0.0f;
}

// Piecewise-constant 1D distribution over [0,1) with n cells proportional to weights.
class Distribution1D {
 public:
  Distribution1D() = default;
  explicit Distribution1D(std::span<const double> weights);
  size_t size() const { return m_weights.size(); }
  double total() const { return m_total; }
  // Discrete: index with probability w_i / total; *pmf receives that probability.
  size_t sample_discrete(double u, double* pmf = nullptr, double* u_remapped = nullptr) const;
  // Continuous: x in [0,1) with density n * w_i / total in cell i.
  double sample_continuous(double u, double* pdf = nullptr, size_t* cell = nullptr) const;
  double pmf(size_t i) const { return m_total > 0 ? m_weights[i] / m_total : 0.0; }
  double pdf(double x) const;

 private:
  std::vector<double> m_weights;
  std::vector<double> m_cdf;  // size n + 1, normalised
  double m_total = 0;
};

// Piecewise-constant 2D distribution over [0,1)^2 on an nx x ny grid (row-major, y outer).
class Distribution2D {
 public:
  Distribution2D() = default;
  Distribution2D(std::span<const double> weights, size_t nx, size_t ny);
  Vec2d sample(Vec2d u, double* pdf = nullptr) const;
  double pdf(Vec2d p) const;
  double total() const { return m_marginal.total(); }
  size_t nx() const { return m_nx; }
  size_t ny() const { return m_ny; }

 private:
  size_t m_nx = 0, m_ny = 0;
  std::vector<Distribution1D> m_conditional;  // one per row y
  Distribution1D m_marginal;                  // over rows
};

}  // namespace lr
