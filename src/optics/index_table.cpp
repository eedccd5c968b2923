#include "optics/index_table.h"

#include <algorithm>

#include "core/error.h"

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

struct Position {
  int interval;
  double u;
};

inline Position locate_one(double nm) {
  const double t = std::clamp((nm - IndexTable::kMin_nm) * (1.0 / IndexTable::kStep_nm), 0.0, double(IndexTable::kIntervals));
  const int i = std::min(int(t), IndexTable::kIntervals - 1);
  return {i, t - i};
}

inline double evaluate_one(const double* c0, const double* c1, const double* c2, const double* c3, Position p) {
  const int i = p.interval;
  const double u = p.u;
  return c0[i] + u * (c1[i] + u * (c2[i] + u * c3[i]));
}

__attribute__((target_clones("avx512f", "avx2", "default")))
void locate_many(const double* __restrict nm, int count, int* __restrict interval, double* __restrict u) {
  for (int i = 0; i < count; ++i) {
    const Position p = locate_one(nm[i]);
    interval[i] = p.interval;
    u[i] = p.u;
  }
}

__attribute__((target_clones("avx512f", "avx2", "default")))
void evaluate_many(const double* __restrict c0, const double* __restrict c1, const double* __restrict c2,
                   const double* __restrict c3, const int* __restrict interval, const double* __restrict u, int count,
                   double* __restrict n) {
  for (int i = 0; i < count; ++i) n[i] = evaluate_one(c0, c1, c2, c3, {interval[i], u[i]});
}

}  // namespace

double IndexTable::at(double wavelength_nm) const {
  return evaluate_one(m_c0.data(), m_c1.data(), m_c2.data(), m_c3.data(), locate_one(wavelength_nm));
}

void IndexTable::locate(const double* wavelength_nm, int count, Positions& positions) {
  LR_CHECK(count >= 0 && count <= Positions::kCapacity);
  positions.count = count;
  locate_many(wavelength_nm, count, positions.interval, positions.u);
}

void IndexTable::evaluate(const Positions& positions, double* n) const {
  evaluate_many(m_c0.data(), m_c1.data(), m_c2.data(), m_c3.data(), positions.interval, positions.u, positions.count, n);
}

}  // namespace lr
