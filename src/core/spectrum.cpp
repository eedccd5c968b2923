#include "core/spectrum.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace lr {
namespace {

constexpr double kCie1931[kSpectrumBins + 1][3] = {
#include "core/cie_1931_table.inc"
};

}  // namespace

Vec3d cie_1931_table_xyz(int index) {
  LR_CHECK(index >= 0 && index <= kSpectrumBins);
  return {kCie1931[index][0], kCie1931[index][1], kCie1931[index][2]};
}

Vec3d linear_srgb_from_xyz(const Vec3d& v) {
  return {3.2406 * v.x - 1.5372 * v.y - 0.4986 * v.z, -0.9689 * v.x + 1.8758 * v.y + 0.0415 * v.z,
          0.0557 * v.x - 0.2040 * v.y + 1.0570 * v.z};
}

SpectralSampler::SpectralSampler() {
  // Bin sensitivities (trapezoid rule), then per-channel normalisation to unit integral.
  Vec3d total{0, 0, 0};
  for (int i = 0; i < kSpectrumBins; ++i) {
    const Vec3d s = (linear_srgb_from_xyz(cie_1931_table_xyz(i)) + linear_srgb_from_xyz(cie_1931_table_xyz(i + 1))) * 0.5;
    m_sensitivity[size_t(i)] = s;
    total += s;
  }
  double abs_total = 0;
  Vec3d lambda_sum{0, 0, 0};
  for (int i = 0; i < kSpectrumBins; ++i) {
    Vec3d& s = m_sensitivity[size_t(i)];
    s = {s.x / total.x, s.y / total.y, s.z / total.z};
    m_pdf[size_t(i)] = std::abs(s.x) + std::abs(s.y) + std::abs(s.z);
    abs_total += m_pdf[size_t(i)];
    lambda_sum += s * (kSpectrumMin_nm + i + 0.5);  // the bin's mean wavelength
  }
  m_mean_nm = {lambda_sum.x, lambda_sum.y, lambda_sum.z};
  m_cdf[0] = 0;
  for (int i = 0; i < kSpectrumBins; ++i) {
    double& p = m_pdf[size_t(i)];
    p /= abs_total;
    LR_CHECK(p > 0);
    m_inv_pdf[size_t(i)] = 1.0 / p;
    m_cdf[size_t(i) + 1] = m_cdf[size_t(i)] + p;
    const Vec3d w = m_sensitivity[size_t(i)] / p;
    m_film_weight[size_t(i)] = vec_cast<float>(w);
  }
  m_cdf[kSpectrumBins] = 1.0;
  int bin = 0;
  for (int j = 0; j < kGuideSize; ++j) {
    const double u = double(j) / kGuideSize;
    while (bin + 1 < kSpectrumBins && m_cdf[size_t(bin) + 1] <= u) ++bin;
    m_guide[size_t(j)] = uint16_t(bin);
  }
}

const SpectralSampler& SpectralSampler::srgb() {
  static const SpectralSampler sampler;
  return sampler;
}

int SpectralSampler::bin_of(double wavelength_nm) {
  if (!(wavelength_nm >= kSpectrumMin_nm && wavelength_nm < kSpectrumMax_nm)) return -1;
  return std::min(int(wavelength_nm - kSpectrumMin_nm), kSpectrumBins - 1);
}

WavelengthSample SpectralSampler::sample(double u) const {
  // The largest bin i with cdf[i] <= u (cdf[i] <= u < cdf[i + 1] for u < 1), from the guide
  // entry at or below u: the same bin as bisection would give.
  int i = m_guide[size_t(std::min(int(u * kGuideSize), kGuideSize - 1))];
  while (i + 1 < kSpectrumBins && m_cdf[size_t(i) + 1] <= u) ++i;
  const double p = m_pdf[size_t(i)];
  // Inside the bin: 1 - 2^-40 nm is at least 8 ulps of a wavelength below the bin's end, so the sum
  // cannot round up to the next bin's start (whose pdf is not p).
  constexpr double below_one = 1.0 - 0x1p-40;
  const double within = std::clamp((u - m_cdf[size_t(i)]) * m_inv_pdf[size_t(i)], 0.0, below_one);
  return {kSpectrumMin_nm + i + within, p, m_film_weight[size_t(i)]};
}

double SpectralSampler::pdf(double wavelength_nm) const {
  const int i = bin_of(wavelength_nm);
  return i < 0 ? 0.0 : m_pdf[size_t(i)];
}

Vec3d SpectralSampler::sensitivity(double wavelength_nm) const {
  const int i = bin_of(wavelength_nm);
  return i < 0 ? Vec3d{0, 0, 0} : m_sensitivity[size_t(i)];
}

}  // namespace lr
