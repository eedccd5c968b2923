// Optical glass: the shipped catalogue (lenses/glass/catalog.tsv, refractiveindex.info's
// makers' data, CC0) and the refractive index n(λ) of a lens medium.
//
// A medium is one of three kinds (lenses/FORMAT.md, "Dispersion"):
//  - nd only: n(λ) = nd at every wavelength (no dispersion: the lens behaves as before);
//  - nd and Vd (the 5th column of a pbrt/Kolb/patent file): a three-term Cauchy model in
//    1/λ² through nd at the d line, nF − nC = (nd − 1)/Vd, and the partial dispersion
//    P_g,F of Schott's normal line;
//  - a catalogue glass: the maker's dispersion formula (refractiveindex.info numbering:
//    2 = Sellmeier-2, 3 = polynomial Σ c λ^e, evaluated generically).
// Wavelengths are in nm at the interfaces of this module (the formulas use µm inside),
// in air, as the makers' formulas are.
#pragma once
#include <array>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/error.h"

namespace lr {

// Fraunhofer lines (nm): d (helium), F and C (hydrogen), g (mercury).
inline constexpr double kWavelengthD_nm = 587.5618;
inline constexpr double kWavelengthF_nm = 486.1327;
inline constexpr double kWavelengthC_nm = 656.2725;
inline constexpr double kWavelengthG_nm = 435.8343;

// One row of the catalogue.
struct CatalogueGlass {
  std::string maker;  // SCHOTT, OHARA, HOYA, CDGM, SUMITA, HIKARI
  std::string name;   // as the maker writes it: N-BK7, S-LAH79, K-VC185(M)
  int formula = 0;    // 2 or 3
  std::vector<double> coefficients;  // C1, C2, ... in the database's numbering (λ in µm)
  double wl_min_um = 0, wl_max_um = 0;  // range the maker fitted the formula over
  std::optional<double> nominal_nd, nominal_vd;  // the maker's catalogue values (may be rounded)
  int source_line = 0;  // line in the catalogue file
  std::string label() const { return maker + " " + name; }
};

// The glass's formula at wavelength_nm. Outside [wl_min, wl_max] the formula is extrapolated
// (every catalogue glass stays finite and monotone over 380-780 nm; tested).
double catalogue_glass_index(const CatalogueGlass& glass, double wavelength_nm);

class GlassCatalogue {
 public:
  // Parses the tab-separated table (header line, 11 columns; lenses/glass/README.md).
  // Throws InputError("path:line:col: ...") on any malformed row or a repeated (maker, glass).
  static GlassCatalogue parse(std::string_view text, const std::string& path);
  static GlassCatalogue load(const std::string& path);

  const std::string& path() const { return m_path; }
  std::span<const CatalogueGlass> glasses() const { return m_glasses; }
  std::vector<std::string> makers() const;  // in the order they first appear

  // Maker and glass names compare case-insensitively ("Schott", "n-bk7"). nullptr if absent.
  const CatalogueGlass* find(std::string_view maker, std::string_view name) const;
  // The glass called `name` of the first maker in maker_order that has one (all makers in
  // catalogue order when maker_order is empty; glass names repeat across makers: F2, SF6).
  // Throws InputError at `where` naming the glass, the makers searched, the catalogue file
  // and the closest names.
  const CatalogueGlass& lookup(std::string_view name, std::span<const std::string> maker_order,
                               const FileLoc& where) const;
  // Up to `count` labels ("SCHOTT N-BK7") nearest to `name` by edit distance, ignoring case
  // (ties in catalogue order), from the makers in maker_order (all when empty).
  std::vector<std::string> closest_names(std::string_view name, std::span<const std::string> maker_order,
                                         size_t count = 3) const;

 private:
  std::string m_path;
  std::vector<CatalogueGlass> m_glasses;
};

// lenses/glass/catalog.tsv of the shipped lens folder (shipped_lens_directory()), read once.
// Throws InputError if it cannot be read.
const GlassCatalogue& shipped_glass_catalogue();

// n(λ) of the medium behind a lens surface. A small value type: the tracers copy it.
class Medium {
 public:
  enum class Kind : unsigned char { Constant, AbbeModel, Catalogue };
  static constexpr int kMaxCoefficients = 16;

  Medium() = default;  // air: n = 1
  static Medium constant(double n);
  // Throws InputError at `where` unless nd > 1 and vd > 0 are finite.
  static Medium from_abbe(double nd, double vd, const FileLoc& where);
  // Throws InputError at `where` if the glass has more coefficients than kMaxCoefficients.
  static Medium from_glass(const CatalogueGlass& glass, const FileLoc& where);

  double index_at(double wavelength_nm) const;
  // The index at the d line. Constant and AbbeModel: the nd given, bit for bit (so that
  // `--dispersion off` and lenses without Vd trace exactly as before).
  double nd() const { return m_nd; }
  Kind kind() const { return m_kind; }
  bool dispersive() const { return m_kind != Kind::Constant; }
  // (nd − 1) / (nF − nC): the given Vd for AbbeModel, from the formula for a catalogue
  // glass; nullopt for a constant index.
  std::optional<double> abbe_number() const;
  const std::string& glass_label() const { return m_label; }  // "SCHOTT N-BK7"; empty unless Catalogue
  bool operator==(const Medium& other) const;

 private:
  Kind m_kind = Kind::Constant;
  double m_nd = 1;
  double m_vd = 0;  // AbbeModel only
  int m_formula = 0;
  int m_count = 0;
  std::array<double, kMaxCoefficients> m_c{};  // Catalogue: C1...; AbbeModel: B, C of n = nd + B Δx + C Δx²
  std::string m_label;
};

// Partial dispersion P_g,F = (ng − nF) / (nF − nC) of Schott's normal line (TIE-29, through
// the reference glasses K7 and F2): P = 0.6438 − 0.001682 Vd. Used by the AbbeModel.
double normal_line_partial_dispersion(double vd);

}  // namespace lr
