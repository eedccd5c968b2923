// What a lens surface reflects (issue 26): the bare Fresnel interface or a thin-film
// coating, at the ray's wavelength and angle, unpolarised (the mean of the s and p
// reflectances: each surface sees unpolarised light; the polarisation a first reflection
// leaves is not carried to the next).
//
// Bare interface (Born & Wolf §1.5.2, the Fresnel equations), with the cosines in the
// incident (n1) and transmitted (n2) media:
//   r_s = (n1 cos_1 - n2 cos_2) / (n1 cos_1 + n2 cos_2),
//   r_p = (n2 cos_1 - n1 cos_2) / (n2 cos_1 + n1 cos_2),   R = (r_s^2 + r_p^2) / 2;
// at normal incidence ((n1 - n2) / (n1 + n2))^2.
//
// Coating: lossless layers (real, constant indices) by the characteristic-matrix (transfer
// matrix) method (Macleod, Thin-Film Optical Filters, 4th ed., §2.2): layer j of index n_j
// and physical thickness d_j has the phase delta_j = 2 pi n_j d_j cos_j / lambda and the
// tilted admittance eta_j = n_j cos_j (s) or n_j / cos_j (p), cos_j from Snell's law
// n_j sin_j = n_1 sin_1 (complex where a layer is crossed beyond its critical angle);
//   [B, C]^T = prod_j [[cos delta_j, i sin delta_j / eta_j], [i eta_j sin delta_j, cos delta_j]] [1, eta_s]^T,
//   r = (eta_0 B - C) / (eta_0 B + C),   T = 4 eta_0 Re(eta_s) / |eta_0 B + C|^2.
// A quarter-wave layer (n d = lambda_0 / 4) on a substrate n_s has, at lambda_0 and normal
// incidence, R = ((n_0 n_s - n_c^2) / (n_0 n_s + n_c^2))^2 (zero for n_c = sqrt(n_0 n_s)).
#pragma once
#include <string>
#include <vector>

namespace lr {

struct CoatingLayer {
  double index = 1;         // real, wavelength-independent
  double thickness_nm = 0;  // physical thickness
  friend bool operator==(const CoatingLayer&, const CoatingLayer&) = default;
};

// Layers listed from the surface's air side to its glass (on a glass-glass surface: from
// the scene side to the film side). No layers: the bare interface.
struct Coating {
  std::vector<CoatingLayer> layers = {};
  std::string name = "none";  // for tables and metadata: "none", "single", a file name
  bool bare() const { return layers.empty(); }
  friend bool operator==(const Coating&, const Coating&) = default;
};

// MgF2 (n = 1.38) a quarter wave thick at 550 nm: the classic single-layer coating.
Coating single_layer_coating(double design_wavelength_nm = 550, double index = 1.38);
// The quarter-half-quarter broadband antireflection design (Macleod §4.2.3; Lockhart and
// King 1947): MgF2 (1.38) lambda/4, ZrO2 (2.15) lambda/2, Al2O3 (1.62) lambda/4 at 550 nm,
// air side first.
Coating quarter_half_quarter_coating(double design_wavelength_nm = 550);

struct StackResponse {
  double reflectance;    // unpolarised
  double transmittance;  // unpolarised; R + T = 1 for lossless layers (below the critical angle)
};
// The stack between an incident medium n_incident and the medium beyond, n_beyond, for light
// arriving at cos_incident (in the incident medium, > 0) at wavelength_nm. `layers` in the
// order the light meets them (last first when `reversed`). Beyond the critical angle of the
// medium beyond: R = 1, T = 0.
StackResponse stack_response(const std::vector<CoatingLayer>& layers, double n_incident, double n_beyond,
                             double cos_incident, double wavelength_nm, bool reversed = false);

// Bare Fresnel reflectance (unpolarised) for cosines in both media (cos_transmitted from
// Snell's law; the caller has ruled out total internal reflection).
inline double fresnel_reflectance(double n1, double n2, double cos_1, double cos_2) {
  const double a = n1 * cos_1, b = n2 * cos_2, c = n2 * cos_1, d = n1 * cos_2;
  const double rs = (a - b) / (a + b), rp = (c - d) / (c + d);
  return 0.5 * (rs * rs + rp * rp);
}

// A surface's reflectance for light arriving from the medium n_from at cos_from into n_to
// (cos_to from Snell, no TIR). `from_air_side`: the light meets the coating's layers in
// their listed order (from the air side, or on a glass-glass surface from the scene side).
double surface_reflectance(const Coating& coating, double n_from, double n_to, double cos_from, double cos_to,
                           double wavelength_nm, bool from_air_side);

}  // namespace lr
