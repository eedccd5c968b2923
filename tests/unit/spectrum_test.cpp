// Spectral camera's wavelengths: the compiled CIE table against the shipped CSV, the
// sensitivities' normalisation, the sampler's pdf (chi-square) and its reserved, stratified
// sampler dimension.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "core/rng.h"
#include "core/spectrum.h"

namespace lr {
namespace {

std::vector<Vec3d> read_cie_csv() {
  std::ifstream in("assets/cie/ciexyz31_1.csv");
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "nm,X,Y,Z\r");  // the file keeps the CIE distribution's CRLF
  std::vector<Vec3d> rows;
  int expected_nm = 380;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    int nm = 0;
    char comma = 0;
    Vec3d v;
    s >> nm >> comma >> v.x >> comma >> v.y >> comma >> v.z;
    EXPECT_EQ(nm, expected_nm++);
    rows.push_back(v);
  }
  return rows;
}

TEST(Spectrum, CompiledCieTableEqualsTheShippedCsv) {
  const std::vector<Vec3d> csv = read_cie_csv();
  ASSERT_EQ(csv.size(), size_t(kSpectrumBins + 1));
  for (int i = 0; i <= kSpectrumBins; ++i) EXPECT_EQ(cie_1931_table_xyz(i), csv[size_t(i)]) << 380 + i;
  // The standard's spot values (CIE 015): y(555) = 1, x peaks at 599 nm.
  EXPECT_EQ(cie_1931_table_xyz(555 - 380).y, 1.0);
  EXPECT_NEAR(cie_1931_table_xyz(599 - 380).x, 1.06291, 5e-6);
  for (int i = 0; i <= kSpectrumBins; ++i) EXPECT_LE(cie_1931_table_xyz(i).x, cie_1931_table_xyz(599 - 380).x);
}

TEST(Spectrum, SrgbMatrixMapsTheD65WhitePointToEqualChannels) {
  // D65 white point (x, y) = (0.3127, 0.3290), Y = 1: linear sRGB (1, 1, 1) to the matrix's
  // 4-digit precision.
  const double x = 0.3127, y = 0.3290;
  const Vec3d rgb = linear_srgb_from_xyz({x / y, 1.0, (1 - x - y) / y});
  EXPECT_NEAR(rgb.x, 1.0, 1e-3);
  EXPECT_NEAR(rgb.y, 1.0, 1e-3);
  EXPECT_NEAR(rgb.z, 1.0, 1e-3);
}

// The sensitivities and pdf the header promises, rebuilt here from the CSV.
struct Reference {
  std::vector<Vec3d> w;    // per 1-nm bin, normalised
  std::vector<double> p;   // per bin
};
Reference reference_from_csv() {
  const std::vector<Vec3d> csv = read_cie_csv();
  Reference r;
  Vec3d total{0, 0, 0};
  for (int i = 0; i < kSpectrumBins; ++i) {
    const Vec3d xyz = (csv[size_t(i)] + csv[size_t(i) + 1]) * 0.5;
    const Vec3d rgb{3.2406 * xyz.x - 1.5372 * xyz.y - 0.4986 * xyz.z, -0.9689 * xyz.x + 1.8758 * xyz.y + 0.0415 * xyz.z,
                    0.0557 * xyz.x - 0.2040 * xyz.y + 1.0570 * xyz.z};
    r.w.push_back(rgb);
    total += rgb;
  }
  double abs_total = 0;
  for (Vec3d& w : r.w) {
    w = w / total;
    r.p.push_back(std::abs(w.x) + std::abs(w.y) + std::abs(w.z));
    abs_total += r.p.back();
  }
  for (double& p : r.p) p /= abs_total;
  return r;
}

TEST(Spectrum, SensitivitiesAndPdfAreTheNormalisedSrgbMatchingFunctions) {
  const SpectralSampler& s = SpectralSampler::srgb();
  const Reference r = reference_from_csv();
  Vec3d integral{0, 0, 0};
  double pdf_integral = 0;
  for (int i = 0; i < kSpectrumBins; ++i) {
    const double nm = 380 + i + 0.25;
    const Vec3d w = s.sensitivity(nm);
    EXPECT_NEAR(w.x, r.w[size_t(i)].x, 1e-15);
    EXPECT_NEAR(w.y, r.w[size_t(i)].y, 1e-15);
    EXPECT_NEAR(w.z, r.w[size_t(i)].z, 1e-15);
    EXPECT_NEAR(s.pdf(nm), r.p[size_t(i)], 1e-15);
    integral += w;
    pdf_integral += s.pdf(nm);
  }
  EXPECT_NEAR(integral.x, 1.0, 1e-12);
  EXPECT_NEAR(integral.y, 1.0, 1e-12);
  EXPECT_NEAR(integral.z, 1.0, 1e-12);
  EXPECT_NEAR(pdf_integral, 1.0, 1e-12);
  EXPECT_EQ(s.pdf(379.9), 0.0);
  EXPECT_EQ(s.pdf(780.0), 0.0);
  // Red's negative lobe (the sRGB primaries lie inside the spectral locus).
  EXPECT_LT(s.sensitivity(500).x, 0.0);
  // Channel centroids in the right order and places.
  EXPECT_NEAR(s.channel_mean_wavelength_nm(0), 620, 25);
  EXPECT_NEAR(s.channel_mean_wavelength_nm(1), 540, 20);
  EXPECT_NEAR(s.channel_mean_wavelength_nm(2), 455, 20);
}

TEST(Spectrum, FilmWeightsAverageToOneInEveryChannel) {
  // E[w / p] over the sampler's own draws: stratified u, so the sum is a quadrature of
  // the bins (error ~ 1/N per bin edge).
  const SpectralSampler& s = SpectralSampler::srgb();
  constexpr int n = 1 << 20;
  Vec3d mean{0, 0, 0};
  for (int k = 0; k < n; ++k) mean += vec_cast<double>(s.sample((k + 0.5) / n).film_weight);
  mean = mean / double(n);
  EXPECT_NEAR(mean.x, 1.0, 1e-4);
  EXPECT_NEAR(mean.y, 1.0, 1e-4);
  EXPECT_NEAR(mean.z, 1.0, 1e-4);
}

TEST(Spectrum, SampledWavelengthsFollowThePdfByChiSquare) {
  // 200k draws from a fixed PCG stream into 40 bins of 10 nm; expected counts from the pdf
  // rebuilt from the CSV. 39 degrees of freedom: the 0.999 quantile is 72.1, so a correct
  // sampler fails with probability 1e-3 (fixed seed: deterministic).
  const SpectralSampler& s = SpectralSampler::srgb();
  const Reference r = reference_from_csv();
  constexpr int draws = 200000, bins = 40;
  std::vector<double> observed(bins, 0), expected(bins, 0);
  for (int i = 0; i < kSpectrumBins; ++i) expected[size_t(i / 10)] += r.p[size_t(i)] * draws;
  Pcg32 rng(9);
  for (int k = 0; k < draws; ++k) {
    const WavelengthSample w = s.sample(rng.next_double());
    ASSERT_GE(w.wavelength_nm, 380.0);
    ASSERT_LT(w.wavelength_nm, 780.0);
    ASSERT_EQ(w.pdf_per_nm, s.pdf(w.wavelength_nm));
    ++observed[size_t((w.wavelength_nm - 380) / 10)];
  }
  double chi2 = 0;
  for (int b = 0; b < bins; ++b) chi2 += (observed[size_t(b)] - expected[size_t(b)]) * (observed[size_t(b)] - expected[size_t(b)]) / expected[size_t(b)];
  EXPECT_LT(chi2, 72.1);
}

TEST(Spectrum, SampleIsMonotoneInUAndUniformWithinABin) {
  const SpectralSampler& s = SpectralSampler::srgb();
  double previous = 0;
  for (int k = 0; k < 10000; ++k) {
    const double nm = s.sample(k / 10000.0).wavelength_nm;
    EXPECT_GE(nm, previous);
    previous = nm;
  }
  EXPECT_EQ(s.sample(0.0).wavelength_nm, 380.0);
  EXPECT_LT(s.sample(std::nextafter(1.0, 0.0)).wavelength_nm, 780.0);
}

TEST(Spectrum, GuidedSampleFindsTheBisectionBinAtEveryCdfEdge) {
  // The CDF rebuilt from the sampler's own pdf, summed in the same order (so the same doubles
  // as its table); the bin for u is the largest i with cdf[i] <= u, which upper_bound gives.
  // Checked at each edge, just below it and at 1e5 points from a fixed PCG stream: u = edge
  // lies in the upper bin, nextafter(edge, 0) in the lower one (and its wavelength inside that bin,
  // not rounded up to the next bin's start).
  const SpectralSampler& s = SpectralSampler::srgb();
  std::vector<double> cdf(kSpectrumBins + 1, 0.0);
  for (int i = 0; i < kSpectrumBins; ++i) cdf[size_t(i) + 1] = cdf[size_t(i)] + s.pdf(380 + i + 0.5);
  cdf[kSpectrumBins] = 1.0;
  auto bisection_bin = [&](double u) {
    return int(std::upper_bound(cdf.begin() + 1, cdf.end() - 1, u) - cdf.begin()) - 1;
  };
  auto sampled_bin = [&](double u) { return int(s.sample(u).wavelength_nm - 380.0); };
  std::vector<double> us;
  for (int i = 0; i < kSpectrumBins; ++i) {
    us.push_back(cdf[size_t(i)]);
    if (i > 0) us.push_back(std::nextafter(cdf[size_t(i)], 0.0));
  }
  us.push_back(std::nextafter(1.0, 0.0));
  Pcg32 rng(17);
  for (int k = 0; k < 100000; ++k) us.push_back(rng.next_double());
  for (double u : us) {
    ASSERT_EQ(sampled_bin(u), bisection_bin(u)) << "u = " << u;
    const WavelengthSample w = s.sample(u);
    ASSERT_EQ(w.pdf_per_nm, s.pdf(w.wavelength_nm)) << "u = " << u;  // the wavelength stays in its bin
  }
}

TEST(Spectrum, ReservedSamplerDimensionIsStratifiedAndLeavesTheSequenceAlone) {
  constexpr int spp = 64;
  std::vector<int> strata(spp, 0);
  for (int i = 0; i < spp; ++i) {
    Sampler with(7, 1234, uint32_t(i)), without(7, 1234, uint32_t(i));
    const Vec2d a0 = with.get_2d_double();
    const double u = with.get_1d_double_reserved(Sampler::kWavelengthDimension);
    // The 1D draw is the first coordinate of the reserved pair.
    EXPECT_EQ(u, with.get_2d_double_reserved(Sampler::kWavelengthDimension).x);
    const Vec2d a1 = with.get_2d_double();
    const Vec2d b0 = without.get_2d_double(), b1 = without.get_2d_double();
    EXPECT_TRUE(a0.x == b0.x && a0.y == b0.y && a1.x == b1.x && a1.y == b1.y);
    ++strata[size_t(u * spp)];
  }
  for (int c : strata) EXPECT_EQ(c, 1);  // one sample per 1/spp stratum
}

}  // namespace
}  // namespace lr
