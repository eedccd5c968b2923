#include "core/sampling.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#if defined(__AVX__)
#include <immintrin.h>
#endif

#include "core/error.h"

namespace lr {

Vec2d concentric_sample_disk(Vec2d u) {
  const double ox = 2.0 * u.x - 1.0;
  const double oy = 2.0 * u.y - 1.0;
  if (ox == 0.0 && oy == 0.0) return {0.0, 0.0};
  constexpr double pi_over_4 = std::numbers::pi / 4.0;
  double r, theta;
  if (std::abs(ox) > std::abs(oy)) {
    r = ox;
    theta = pi_over_4 * (oy / ox);
  } else {
    r = oy;
    theta = 2.0 * pi_over_4 - pi_over_4 * (ox / oy);
  }
  return {r * std::cos(theta), r * std::sin(theta)};
}

Vec2d inverse_concentric_sample_disk(Vec2d p) {
  const double r = std::sqrt(p.x * p.x + p.y * p.y);
  if (r == 0.0) return {0.5, 0.5};
  constexpr double pi_over_4 = std::numbers::pi / 4.0;
  double phi = std::atan2(p.y, p.x);  // (-pi, pi]
  if (phi < -pi_over_4) phi += 2.0 * std::numbers::pi;  // [-pi/4, 7pi/4)
  double a, b;  // square coordinates in [-1, 1]
  if (phi < pi_over_4) {              // right wedge: r = a, theta = pi/4 * b/a
    a = r;
    b = phi * a / pi_over_4;
  } else if (phi < 3 * pi_over_4) {   // top: r = b, theta = pi/2 - pi/4 * a/b
    b = r;
    a = (2 * pi_over_4 - phi) * b / pi_over_4;
  } else if (phi < 5 * pi_over_4) {   // left: r = a < 0, theta = pi + pi/4 * b/a
    a = -r;
    b = (phi - 4 * pi_over_4) * a / pi_over_4;
  } else {                            // bottom: r = b < 0, theta = 3pi/2 - pi/4 * a/b
    b = -r;
    a = (6 * pi_over_4 - phi) * b / pi_over_4;
  }
  return {(a + 1.0) * 0.5, (b + 1.0) * 0.5};
}

namespace {

// Eight floats (GCC/Clang vector extensions: AVX where the target has it, the same float
// arithmetic lane by lane in any case). cosine_sample_hemisphere's arithmetic below is a
// template over float and F32x8, so that the lanes compute exactly the scalar values.
// Without AVX, GCC and Clang warn that passing such a vector by value has another ABI; these
// functions are internal to this file, so no call crosses an ABI boundary. (For the rest of
// the file: GCC reports the returns at its end.)
#pragma GCC diagnostic ignored "-Wpsabi"
using F32x8 = float __attribute__((vector_size(32)));
using I32x8 = int32_t __attribute__((vector_size(32)));

float abs_of(float x) { return std::abs(x); }
F32x8 abs_of(F32x8 x) { return F32x8(I32x8(x) & 0x7fffffff); }
float max_zero(float x) { return std::max(0.0f, x); }  // (0 < x) ? x : 0, so 0 for NaN
F32x8 max_zero(F32x8 x) { return 0.0f < x ? x : F32x8{}; }
float sqrt_of(float x) { return std::sqrt(x); }
F32x8 sqrt_of(F32x8 x) {
#if defined(__AVX__)
  return _mm256_sqrt_ps(x);
#else
  for (int i = 0; i < 8; ++i) x[i] = std::sqrt(x[i]);
  return x;
#endif
}

// cos and sin of x for |x| <= pi/4 by their Taylor series to x^10 and x^11: truncation
// below 2e-9, under float rounding, and no libm call or range reduction.
template <class T>
void cos_sin_small(T x, T* c, T* s) {
  const T x2 = x * x;
  *c = 1.0f + x2 * (-1.0f / 2 + x2 * (1.0f / 24 + x2 * (-1.0f / 720 + x2 * (1.0f / 40320 + x2 * (-1.0f / 3628800)))));
  *s = x * (1.0f + x2 * (-1.0f / 6 + x2 * (1.0f / 120 + x2 * (-1.0f / 5040 + x2 * (1.0f / 362880 + x2 * (-1.0f / 39916800))))));
}

// The concentric map in float; its angle is pi/4 * t (|t| <= 1) from the x axis in the left
// and right wedges, and pi/2 - pi/4 * t in the top and bottom ones, where cos and sin swap.
// The wedge is a coin flip per sample, so selects rather than branches (a mispredicted branch
// costs more than the map); the same arithmetic either way. The centre (ox = oy = 0) is the
// caller's: here it divides 0 by 0.
template <class T>
void cosine_hemisphere_of(T ox, T oy, T* x, T* y, T* z) {
  constexpr float pi_over_4 = std::numbers::pi_v<float> / 4.0f;
  const auto left_right = abs_of(ox) > abs_of(oy);
  const T r = left_right ? ox : oy;
  T c, s;
  cos_sin_small(pi_over_4 * ((left_right ? oy : ox) / r), &c, &s);
  const T dx = r * (left_right ? c : s), dy = r * (left_right ? s : c);
  const T q = 1.0f - dx * dx - dy * dy;
  *x = dx;
  *y = dy;
  *z = sqrt_of(max_zero(q));
}

}  // namespace

Vec3f cosine_sample_hemisphere(Vec2f u) {
  const float ox = 2.0f * u.x - 1.0f, oy = 2.0f * u.y - 1.0f;
  if (ox == 0.0f && oy == 0.0f) return {0.0f, 0.0f, 1.0f};
  Vec3f d;
  cosine_hemisphere_of(ox, oy, &d.x, &d.y, &d.z);
  return d;
}

void cosine_sample_hemispheres(std::span<const Vec2f> u, std::span<Vec3f> out) {
  LR_CHECK(out.size() == u.size());
  for (size_t first = 0; first < u.size(); first += 8) {
    const size_t n = std::min<size_t>(8, u.size() - first);
    F32x8 ux{}, uy{};
    for (size_t i = 0; i < n; ++i) {
      ux[i] = u[first + i].x;
      uy[i] = u[first + i].y;
    }
    const F32x8 ox = 2.0f * ux - 1.0f, oy = 2.0f * uy - 1.0f;
    F32x8 x, y, z;
    cosine_hemisphere_of(ox, oy, &x, &y, &z);
    const I32x8 centre = (ox == 0.0f) & (oy == 0.0f);
    x = centre ? F32x8{} : x;
    y = centre ? F32x8{} : y;
    z = centre ? F32x8{} + 1.0f : z;
    for (size_t i = 0; i < n; ++i) out[first + i] = {x[i], y[i], z[i]};
  }
}

Vec3f uniform_sample_sphere(Vec2f u) {
  const float z = 1.0f - 2.0f * u.x;
  const float r = std::sqrt(std::max(0.0f, 1.0f - z * z));
  const float phi = 2.0f * std::numbers::pi_v<float> * u.y;
  return {r * std::cos(phi), r * std::sin(phi), z};
}


Distribution1D::Distribution1D(std::span<const double> weights, bool guided)
    : m_weights(weights.begin(), weights.end()), m_cdf(weights.size() + 1, 0.0) {
  LR_CHECK(!weights.empty());
  for (size_t i = 0; i < weights.size(); ++i) {
    LR_CHECK(weights[i] >= 0.0 && std::isfinite(weights[i]));
    m_cdf[i + 1] = m_cdf[i] + weights[i];
  }
  m_total = m_cdf.back();
  if (m_total > 0)
    for (double& c : m_cdf) c /= m_total;
  else
    for (size_t i = 0; i <= weights.size(); ++i) m_cdf[i] = double(i) / double(weights.size());
  m_cdf.back() = 1.0;
  if (weights.size() <= kCountedCells) {
    const size_t n = weights.size();
    CountedCells t;
    t.edges.fill(2.0f);
    for (size_t k = 1; k < n; ++k) {
      float edge = float(m_cdf[k]);
      if (double(edge) < m_cdf[k]) edge = std::nextafter(edge, 2.0f);
      t.edges[k - 1] = edge;
    }
    for (size_t c = 0; c < kCountedCells; ++c) {
      // sample_discrete's steps after find_cell (counts of n or more never occur).
      size_t i = std::min(c, n - 1);
      while (m_cdf[i + 1] - m_cdf[i] <= 0.0 && i + 1 < n) ++i;
      t.cell[c] = uint32_t(i);
      t.pmf[c] = float(m_cdf[i + 1] - m_cdf[i]);
    }
    m_counted = t;
  }
  if (guided && weights.size() <= std::numeric_limits<uint32_t>::max()) {
    const size_t n = weights.size();
    m_guide.resize(n);
    size_t i = 0;
    for (size_t j = 0; j < n; ++j) {
      const double u = double(j) / double(n);
      while (i + 1 < n && m_cdf[i + 1] <= u) ++i;
      m_guide[j] = uint32_t(i);
    }
  }
}

size_t Distribution1D::find_cell_by_bisection(double u) const {
  const auto it = std::upper_bound(m_cdf.begin(), m_cdf.end(), u);
  return size_t(std::clamp<ptrdiff_t>(it - m_cdf.begin() - 1, 0, ptrdiff_t(m_weights.size()) - 1));
}

double Distribution1D::sample_continuous(double u, double* pdf_out, size_t* cell) const {
  double pmf_i = 0, rest = 0;
  const size_t i = sample_discrete(u, &pmf_i, &rest);
  if (pdf_out) *pdf_out = pmf_i * double(m_weights.size());
  if (cell) *cell = i;
  return std::min((double(i) + rest) / double(m_weights.size()), 0x1.fffffffffffffp-1);
}

double Distribution1D::pdf(double x) const {
  if (x < 0.0 || x >= 1.0) return 0.0;
  const size_t i = std::min(size_t(x * double(m_weights.size())), m_weights.size() - 1);
  return (m_cdf[i + 1] - m_cdf[i]) * double(m_weights.size());
}

Distribution2D::Distribution2D(std::span<const double> weights, size_t nx, size_t ny) : m_nx(nx), m_ny(ny) {
  LR_CHECK(weights.size() == nx * ny && nx > 0 && ny > 0);
  std::vector<double> row_totals(ny);
  m_conditional.reserve(ny);
  for (size_t y = 0; y < ny; ++y) {
    m_conditional.emplace_back(weights.subspan(y * nx, nx));
    row_totals[y] = m_conditional.back().total();
  }
  m_marginal = Distribution1D(row_totals);
}

Vec2d Distribution2D::sample(Vec2d u, double* pdf_out) const {
  double pdf_y = 0, pdf_x = 0;
  size_t row = 0;
  const double y = m_marginal.sample_continuous(u.y, &pdf_y, &row);
  const double x = m_conditional[row].sample_continuous(u.x, &pdf_x);
  if (pdf_out) *pdf_out = pdf_x * pdf_y;
  return {x, y};
}

double Distribution2D::pdf(Vec2d p) const {
  if (p.x < 0 || p.x >= 1 || p.y < 0 || p.y >= 1) return 0.0;
  const size_t row = std::min(size_t(p.y * double(m_ny)), m_ny - 1);
  return m_marginal.pdf(p.y) * m_conditional[row].pdf(p.x);
}

}  // namespace lr
