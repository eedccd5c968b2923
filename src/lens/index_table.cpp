#include "lens/index_table.h"

#include <algorithm>

namespace lr {

IndexTable::IndexTable(const Medium& medium) {
  // Slopes by central differences of the formula: error ~ δ² n''' / 6 < 1e-12 per nm and
  // rounding ~ 1e-16 / δ, both negligible against the interpolation error.
  constexpr double delta_nm = 1e-3;
  auto slope = [&](double nm) { return (medium.index_at(nm + delta_nm) - medium.index_at(nm - delta_nm)) / (2 * delta_nm); };
  for (int i = 0; i < kIntervals; ++i) {
    const double a = kMin_nm + i * kStep_nm, b = a + kStep_nm;
    const double n0 = medium.index_at(a), n1 = medium.index_at(b);
    const double d0 = slope(a) * kStep_nm, d1 = slope(b) * kStep_nm;  // per unit u
    m_c0[size_t(i)] = n0;
    m_c1[size_t(i)] = d0;
    m_c2[size_t(i)] = 3 * (n1 - n0) - 2 * d0 - d1;
    m_c3[size_t(i)] = 2 * (n0 - n1) + d0 + d1;
  }
}

namespace {

inline double evaluate_one(const double* c0, const double* c1, const double* c2, const double* c3, double nm) {
  const double t = std::clamp((nm - IndexTable::kMin_nm) * (1.0 / IndexTable::kStep_nm), 0.0, double(IndexTable::kIntervals));
  const int i = std::min(int(t), IndexTable::kIntervals - 1);
  const double u = t - i;
  return c0[i] + u * (c1[i] + u * (c2[i] + u * c3[i]));
}

__attribute__((target_clones("avx512f", "avx2", "default")))
void evaluate_many(const double* __restrict c0, const double* __restrict c1, const double* __restrict c2,
                   const double* __restrict c3, const double* __restrict nm, int count, double* __restrict n) {
  for (int i = 0; i < count; ++i) n[i] = evaluate_one(c0, c1, c2, c3, nm[i]);
}

}  // namespace

double IndexTable::at(double wavelength_nm) const {
  return evaluate_one(m_c0.data(), m_c1.data(), m_c2.data(), m_c3.data(), wavelength_nm);
}

void IndexTable::evaluate(const double* wavelength_nm, int count, double* n) const {
  evaluate_many(m_c0.data(), m_c1.data(), m_c2.data(), m_c3.data(), wavelength_nm, count, n);
}

}  // namespace lr
