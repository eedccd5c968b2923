#include "optics/coating.h"

#include <cmath>
#include <complex>
#include <numbers>

namespace lr {

namespace {

using Complex = std::complex<double>;

// The characteristic-matrix product for one polarisation (coating.h): the stack's r and t
// as reflectance and transmittance, with the tilted admittances of the incident medium and
// the medium beyond.
StackResponse polarised_response(const std::vector<CoatingLayer>& layers, bool reversed, double wavelength_nm,
                                 Complex sin_incident, double n_incident, Complex eta_incident, Complex eta_beyond,
                                 bool p_polarised) {
  Complex m00 = 1, m01 = 0, m10 = 0, m11 = 1;
  const size_t n = layers.size();
  for (size_t k = 0; k < n; ++k) {
    const CoatingLayer& layer = layers[reversed ? n - 1 - k : k];
    const Complex sin_j = n_incident * sin_incident / layer.index;
    const Complex cos_j = std::sqrt(1.0 - sin_j * sin_j);
    const Complex eta = p_polarised ? layer.index / cos_j : layer.index * cos_j;
    const Complex delta = 2.0 * std::numbers::pi * layer.index * layer.thickness_nm * cos_j / wavelength_nm;
    const Complex c = std::cos(delta), s = Complex(0, 1) * std::sin(delta);
    // M <- M [[c, s / eta], [eta s, c]]
    const Complex a00 = m00 * c + m01 * eta * s, a01 = m00 * s / eta + m01 * c;
    const Complex a10 = m10 * c + m11 * eta * s, a11 = m10 * s / eta + m11 * c;
    m00 = a00, m01 = a01, m10 = a10, m11 = a11;
  }
  const Complex b = m00 + m01 * eta_beyond, c = m10 + m11 * eta_beyond;
  const Complex denominator = eta_incident * b + c;
  const Complex r = (eta_incident * b - c) / denominator;
  const double t = 4.0 * eta_incident.real() * eta_beyond.real() / std::norm(denominator);
  return {std::norm(r), t};
}

// The same product where every layer is crossed at a real angle (n_incident sin_incident
// below each layer's index) and the media on both sides pass the light (real admittances):
// each layer's matrix is [[c, i s / eta], [i eta s, c]] with c, s, eta real, so the product
// keeps the form [[a, i b], [i g, d]] with a, b, g, d real and is done in real arithmetic
// (the complex one costs several times more per crossing).
StackResponse polarised_response_real(const std::vector<CoatingLayer>& layers, bool reversed, double wavelength_nm,
                                      double sin_incident, double n_incident, double eta_incident, double eta_beyond,
                                      bool p_polarised) {
  double a = 1, b = 0, g = 0, d = 1;
  const size_t n = layers.size();
  for (size_t k = 0; k < n; ++k) {
    const CoatingLayer& layer = layers[reversed ? n - 1 - k : k];
    const double sin_j = n_incident * sin_incident / layer.index;
    const double cos_j = std::sqrt(1.0 - sin_j * sin_j);
    const double eta = p_polarised ? layer.index / cos_j : layer.index * cos_j;
    const double delta = 2.0 * std::numbers::pi * layer.index * layer.thickness_nm * cos_j / wavelength_nm;
    const double c = std::cos(delta), s = std::sin(delta);
    const double a1 = a * c - b * eta * s, b1 = a * s / eta + b * c;
    const double g1 = g * c + d * eta * s, d1 = d * c - g * s / eta;
    a = a1, b = b1, g = g1, d = d1;
  }
  // B = a + i b eta_beyond, C = i g + d eta_beyond; r = (eta_i B - C) / (eta_i B + C).
  const double re_num = eta_incident * a - d * eta_beyond, im_num = eta_incident * b * eta_beyond - g;
  const double re_den = eta_incident * a + d * eta_beyond, im_den = eta_incident * b * eta_beyond + g;
  const double den2 = re_den * re_den + im_den * im_den;
  return {(re_num * re_num + im_num * im_num) / den2, 4.0 * eta_incident * eta_beyond / den2};
}

}  // namespace

Coating single_layer_coating(double design_wavelength_nm, double index) {
  return {.layers = {{index, design_wavelength_nm / (4.0 * index)}}, .name = "single"};
}

Coating quarter_half_quarter_coating(double design_wavelength_nm) {
  const auto quarter = [&](double n, double q) { return CoatingLayer{n, q * design_wavelength_nm / (4.0 * n)}; };
  return {.layers = {quarter(1.38, 1), quarter(2.15, 2), quarter(1.62, 1)}, .name = "multi"};
}

StackResponse stack_response(const std::vector<CoatingLayer>& layers, double n_incident, double n_beyond,
                             double cos_incident, double wavelength_nm, bool reversed) {
  const double sin2 = std::max(0.0, 1.0 - cos_incident * cos_incident);
  const double sin2_beyond = n_incident * n_incident * sin2 / (n_beyond * n_beyond);
  if (sin2_beyond >= 1.0) return {1.0, 0.0};  // total internal reflection: the layers cannot pass light either
  const double cos_beyond = std::sqrt(1.0 - sin2_beyond);
  bool real_angles = true;
  for (const CoatingLayer& layer : layers) real_angles = real_angles && n_incident * n_incident * sin2 < layer.index * layer.index;
  if (real_angles) {
    const double sin_real = std::sqrt(sin2);
    const StackResponse s = polarised_response_real(layers, reversed, wavelength_nm, sin_real, n_incident,
                                                    n_incident * cos_incident, n_beyond * cos_beyond, false);
    const StackResponse p = polarised_response_real(layers, reversed, wavelength_nm, sin_real, n_incident,
                                                    n_incident / cos_incident, n_beyond / cos_beyond, true);
    return {0.5 * (s.reflectance + p.reflectance), 0.5 * (s.transmittance + p.transmittance)};
  }
  const Complex sin_incident = std::sqrt(sin2);
  const StackResponse s = polarised_response(layers, reversed, wavelength_nm, sin_incident, n_incident, n_incident * cos_incident,
                                             n_beyond * cos_beyond, false);
  const StackResponse p = polarised_response(layers, reversed, wavelength_nm, sin_incident, n_incident, n_incident / cos_incident,
                                             n_beyond / cos_beyond, true);
  return {0.5 * (s.reflectance + p.reflectance), 0.5 * (s.transmittance + p.transmittance)};
}

double surface_reflectance(const Coating& coating, double n_from, double n_to, double cos_from, double cos_to,
                           double wavelength_nm, bool from_air_side) {
  if (coating.bare()) return fresnel_reflectance(n_from, n_to, cos_from, cos_to);
  return stack_response(coating.layers, n_from, n_to, cos_from, wavelength_nm, !from_air_side).reflectance;
}

}  // namespace lr
