// Warps from the unit square and piecewise-constant distributions.
#pragma once
#include <algorithm>
#include <array>
#include <cstdint>
#include <optional>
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
// cosine_sample_hemisphere of every u, eight at a time in vector lanes (lane by lane its
// arithmetic: the same values). The path tracer draws its live paths' diffuse directions so.
void cosine_sample_hemispheres(std::span<const Vec2f> u, std::span<Vec3f> out);
Vec3f uniform_sample_sphere(Vec2f u);
// Uniform point on a triangle as barycentrics (b1, b2); b0 = 1 - b1 - b2. Heitz 2019, "A
// Low-Distortion Map Between Triangle and Square". Inline: every light sample of an area
// light takes one.
inline Vec2f uniform_sample_triangle(Vec2f u) {
  const bool lower = u.x < u.y;
  const float b0 = lower ? u.x / 2 : u.x - u.y / 2;
  const float b1 = lower ? u.y - u.x / 2 : u.y / 2;
  return {b1, 1.0f - b0 - b1};
}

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
  // `guided`: also build a guide table (Chen and Asau 1974), one entry per cell, so that
  // sample_discrete starts next to its answer instead of bisecting the CDF: constant
  // expected time however many cells (the light sampler's 10,000 emissive triangles)
  // for 4 more bytes a cell. The cell drawn for a given u is the same either way.
  explicit Distribution1D(std::span<const double> weights, bool guided = false);
  size_t size() const { return m_weights.size(); }
  double total() const { return m_total; }
  // Discrete: index with probability w_i / total; *pmf receives that probability.
  // Inline (with find_cell): the light sampler draws one per path vertex.
  size_t sample_discrete(double u, double* pmf = nullptr, double* u_remapped = nullptr) const {
    size_t i = find_cell(u);
    // Skip zero-width cells that upper_bound can land on at their shared edge.
    while (m_cdf[i + 1] - m_cdf[i] <= 0.0 && i + 1 < m_weights.size()) ++i;
    const double width = m_cdf[i + 1] - m_cdf[i];
    if (pmf) *pmf = width;
    if (u_remapped) *u_remapped = width > 0 ? std::min((u - m_cdf[i]) / width, 0x1.fffffffffffffp-1) : 0.0;
    return i;
  }
  // sample_discrete(double(u), &pmf) for a float u, with *pmf = float(pmf): the same cell and
  // value. With a few cells (the light selection of most scenes) the cell comes from float
  // compares against the CDF's edges and a table (no conversions, no double compares, no
  // loop over zero-width cells).
  size_t sample_discrete_float(float u, float* pmf) const {
    if (m_counted && u >= 0.0f && u < 1.0f) {
      size_t count = 0;
      for (float edge : m_counted->edges) count += edge <= u;
      *pmf = m_counted->pmf[count];
      return m_counted->cell[count];
    }
    double pmf_d = 0;
    const size_t i = sample_discrete(double(u), &pmf_d);
    *pmf = float(pmf_d);
    return i;
  }
  // Continuous: x in [0,1) with density n * w_i / total in cell i.
  double sample_continuous(double u, double* pdf = nullptr, size_t* cell = nullptr) const;
  double pmf(size_t i) const { return m_total > 0 ? m_weights[i] / m_total : 0.0; }
  double pdf(double x) const;

 private:
  // The largest cell i with cdf[i] <= u (clamped to the cells): upper_bound's answer.
  size_t find_cell(double u) const {
    const size_t n = m_weights.size();
    if (n <= kCountedCells && u >= 0.0 && u < 1.0) {
      // A few cells (a scene's handful of emissive triangles): the cdf is non-decreasing, so
      // the largest i with cdf[i] <= u is the number of cdf[1 .. n - 1] <= u: independent
      // compares instead of a guide lookup and two searching loops.
      size_t i = 0;
      for (size_t k = 1; k < n; ++k) i += m_cdf[k] <= u;
      return i;
    }
    if (!m_guide.empty() && u >= 0.0 && u < 1.0) {
      // The guide entry of u's n-th is within a few cells of the answer (one on average); the
      // backward step covers u * n rounding up to the next entry.
      size_t i = m_guide[std::min(size_t(u * double(n)), n - 1)];
      while (i > 0 && m_cdf[i] > u) --i;
      while (i + 1 < n && m_cdf[i + 1] <= u) ++i;
      return i;
    }
    return find_cell_by_bisection(u);
  }
  size_t find_cell_by_bisection(double u) const;
  static constexpr size_t kCountedCells = 8;
  // sample_discrete_float's tables for at most kCountedCells cells. edges[k] is the smallest
  // float at or above cdf[k + 1] (for a float u, u >= edges[k] exactly when double(u) >=
  // cdf[k + 1]), padded with 2 (above every u < 1); for each count c of edges at or below u,
  // cell[c] is the cell sample_discrete draws (find_cell's answer c, zero-width cells
  // skipped) and pmf[c] its width as a float.
  struct CountedCells {
    std::array<float, kCountedCells - 1> edges;
    std::array<uint32_t, kCountedCells> cell;
    std::array<float, kCountedCells> pmf;
  };
  std::optional<CountedCells> m_counted;
  std::vector<double> m_weights;
  std::vector<double> m_cdf;  // size n + 1, normalised
  // Guided: m_guide[j] is the cell holding u = j / n, the largest i < n with cdf[i] <= j / n.
  std::vector<uint32_t> m_guide;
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
