// Wavelengths for the spectral camera (issue 9): the CIE 1931 colour matching functions, the
// linear-sRGB channel sensitivities made from them, and the sampler that draws a camera
// sample's wavelength with the film weights that turn the sample's RGB radiance into its
// contribution to the RGB film.
//
// The scene stays RGB. A camera sample at wavelength λ (pdf p(λ)) adds L_c w_c(λ) / p(λ) to
// channel c, where w_c is the channel's sensitivity normalised to ∫ w_c dλ = 1 over 380-780 nm:
// E[w_c / p] = 1, so with a lens that does not disperse the expected image is the RGB
// camera's, and with one that does, channel c is the w_c-weighted mean of the images at
// each wavelength. w_c has negative lobes (the sRGB primaries lie inside the spectral locus:
// red is negative from about 440 to 545 nm), so fringes can hold slightly negative values.
//
// Everything is piecewise constant on the 400 one-nanometre bins [380 + i, 381 + i): each
// bin's value is the mean of the table values at its two ends (trapezoid rule), so the
// normalisation holds exactly for the sums the estimator sees.
#pragma once
#include <array>
#include <cstdint>

#include "core/vec.h"

namespace lr {

inline constexpr double kSpectrumMin_nm = 380.0;
inline constexpr double kSpectrumMax_nm = 780.0;
inline constexpr int kSpectrumBins = 400;  // 1 nm each

// CIE 1931 2-degree observer (x̄, ȳ, z̄) at the table's integer wavelength 380 + i, i in [0, 400].
Vec3d cie_1931_table_xyz(int index);
// Linear sRGB from CIE XYZ (IEC 61966-2-1, D65 white).
Vec3d linear_srgb_from_xyz(const Vec3d& xyz);

struct WavelengthSample {
  double wavelength_nm = 0;
  double pdf_per_nm = 0;
  Vec3f film_weight;  // w(λ) / p(λ): multiplies the sample's RGB radiance
};

// The sampler: p(λ) ∝ |w_R(λ)| + |w_G(λ)| + |w_B(λ)| (importance sampling by the channel
// sensitivities, so that |w_c / p| <= sum_c ∫ |w_c| and no channel's weight blows up).
class SpectralSampler {
 public:
  static const SpectralSampler& srgb();  // the one the camera uses (built once)

  // u in [0, 1) (the sample's own stratified dimension): inverse CDF over the bins, then
  // uniform within the bin. Monotone in u. Called once per camera sample: the bin is found
  // through a guide table (Chen and Asau 1974) in one or two steps, not by bisection.
  WavelengthSample sample(double u) const;
  double pdf(double wavelength_nm) const;  // 0 outside [380, 780)
  // The normalised sensitivities w_c(λ) (1/nm; 0 outside [380, 780)).
  Vec3d sensitivity(double wavelength_nm) const;
  // ∫ λ w_c dλ (∫ w_c = 1): the wavelength at which a channel's centroid sits when image
  // positions change linearly with λ.
  double channel_mean_wavelength_nm(int channel) const { return m_mean_nm[size_t(channel)]; }

 private:
  SpectralSampler();
  static int bin_of(double wavelength_nm);  // -1 outside
  std::array<Vec3d, kSpectrumBins> m_sensitivity{};
  std::array<double, kSpectrumBins> m_pdf{};
  std::array<double, kSpectrumBins> m_inv_pdf{};  // 1 / m_pdf: a multiplication per sample
  std::array<double, kSpectrumBins + 1> m_cdf{};
  // m_guide[j]: the largest bin i with cdf[i] <= j / kGuideSize, where the search for u in
  // [j, j + 1) / kGuideSize starts (kGuideSize a power of two: j / kGuideSize is exact).
  static constexpr int kGuideSize = 1024;
  std::array<uint16_t, kGuideSize> m_guide{};
  std::array<Vec3f, kSpectrumBins> m_film_weight{};
  std::array<double, 3> m_mean_nm{};
};

}  // namespace lr
