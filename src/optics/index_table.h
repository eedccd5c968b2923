// A cheap per-ray refractive index for the 64-ray batch tracer: n(λ) of one Medium as a
// piecewise cubic Hermite interpolant over 380-780 nm, knots every 2 nm, with values and
// slopes from the exact formula (Medium::index_at, which the scalar tracer and the lens
// analyses use). The error bound of cubic Hermite interpolation is h⁴ max|n''''| / 384
// (Burden & Faires, Numerical Analysis §3.4); the largest |n''''| of the 1,610 catalogue
// glasses over 380-780 nm is 4.9e-8 nm⁻⁴, so with h = 2 nm the index is within 2e-9 of the
// formula: tested below 1e-8 for every catalogue glass (tests/lens/index_table_test.cpp),
// far below the 1e-6 that would move a focus by a visible amount.
#pragma once
#include <array>

#include "optics/glass.h"

namespace lr {

class IndexTable {
 public:
  static constexpr double kMin_nm = 380.0, kMax_nm = 780.0, kStep_nm = 2.0;
  static constexpr int kIntervals = 200;

  explicit IndexTable(const Medium& medium);
  // Wavelengths outside [380, 780] nm are clamped to it.
  double at(double wavelength_nm) const;
  // Where wavelengths fall among the knots, which every table shares: a batch locates its
  // rays once and then evaluates each medium from these positions.
  struct Positions {
    static constexpr int kCapacity = 64;  // LensRayBatch::kCapacity
    alignas(64) int interval[kCapacity];
    alignas(64) double u[kCapacity];  // in [0, 1] across the interval
    int count = 0;
  };
  static void locate(const double* wavelength_nm, int count, Positions& positions);
  // n[i] = at(wavelength_nm[i]) for the located wavelengths (vectorised).
  void evaluate(const Positions& positions, double* n) const;

 private:
  // n = c0 + u (c1 + u (c2 + u c3)) with u in [0, 1] across interval i.
  alignas(64) std::array<double, kIntervals> m_c0{}, m_c1{}, m_c2{}, m_c3{};
};

}  // namespace lr
