// Glass catalogue reader and the dispersion formulas (lenses/glass/README.md,
// lenses/FORMAT.md "Dispersion").
#include "optics/glass.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>

#include "optics/shipped_data.h"

namespace lr {
namespace {

constexpr const char* kColumns[] = {"maker",  "glass",  "formula", "coefficients", "wl_min_um",  "wl_max_um",
                                    "nd_calc", "vd_calc", "nd_db",   "vd_db",        "source_path"};
constexpr int kColumnCount = 11;

std::string format_number(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

char lower(char c) { return (c >= 'A' && c <= 'Z') ? char(c - 'A' + 'a') : c; }

bool equal_ignoring_case(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (lower(a[i]) != lower(b[i])) return false;
  return true;
}

// Levenshtein distance, ignoring case (two rows of the dynamic programme).
size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t substitute = prev[j - 1] + (lower(a[i - 1]) == lower(b[j - 1]) ? 0 : 1);
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, substitute});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

// A field of a tab-separated line, with its 1-based column for messages.
struct Field {
  std::string_view text;
  int column = 0;
};

std::vector<Field> split_tabs(std::string_view line) {
  std::vector<Field> fields;
  size_t start = 0;
  while (true) {
    const size_t tab = line.find('\t', start);
    const size_t end = tab == std::string_view::npos ? line.size() : tab;
    fields.push_back({line.substr(start, end - start), int(start) + 1});
    if (tab == std::string_view::npos) break;
    start = tab + 1;
  }
  return fields;
}

double parse_number(std::string_view word, const FileLoc& where, const char* what) {
  double value = 0;
  std::string_view digits = word;
  if (digits.size() > 1 && digits[0] == '+') digits.remove_prefix(1);
  const auto [ptr, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
  if (word.empty() || ec != std::errc() || ptr != digits.data() + digits.size() || !std::isfinite(value))
    throw InputError(where, std::string("expected a finite number for ") + what + ", found '" + std::string(word) + "'");
  return value;
}

CatalogueGlass parse_row(const std::vector<Field>& f, const std::string& path, int line) {
  auto at = [&](int i) { return FileLoc{path, line, f[size_t(i)].column}; };
  CatalogueGlass g;
  g.maker = std::string(f[0].text);
  g.name = std::string(f[1].text);
  g.source_line = line;
  if (g.maker.empty()) throw InputError(at(0), "empty maker");
  if (g.name.empty()) throw InputError(at(1), "empty glass name");
  const double formula = parse_number(f[2].text, at(2), "the formula number");
  if (formula != 2 && formula != 3)
    throw InputError(at(2), "dispersion formula " + std::string(f[2].text) +
                                " is not supported (2: Sellmeier-2, 3: polynomial)");
  g.formula = int(formula);
  // Coefficients: tokens separated by single spaces.
  std::string_view coeffs = f[3].text;
  size_t pos = 0;
  while (pos <= coeffs.size()) {
    size_t space = coeffs.find(' ', pos);
    if (space == std::string_view::npos) space = coeffs.size();
    g.coefficients.push_back(parse_number(coeffs.substr(pos, space - pos),
                                          {path, line, f[3].column + int(pos)}, "a coefficient"));
    pos = space + 1;
  }
  // C1 then (factor, pole) or (factor, exponent) pairs.
  if (g.coefficients.size() % 2 == 0 || g.coefficients.size() < 3)
    throw InputError(at(3), "expected C1 and pairs of coefficients (an odd number, at least 3), found " +
                                std::to_string(g.coefficients.size()));
  g.wl_min_um = parse_number(f[4].text, at(4), "wl_min_um");
  g.wl_max_um = parse_number(f[5].text, at(5), "wl_max_um");
  if (!(g.wl_min_um > 0 && g.wl_min_um < g.wl_max_um))
    throw InputError(at(4), "the wavelength range must satisfy 0 < wl_min_um < wl_max_um, found " +
                                format_number(g.wl_min_um) + " .. " + format_number(g.wl_max_um));
  // nd_calc / vd_calc are the builder's own check values; the maker's nominal values may be empty.
  parse_number(f[6].text, at(6), "nd_calc");
  parse_number(f[7].text, at(7), "vd_calc");
  if (!f[8].text.empty()) g.nominal_nd = parse_number(f[8].text, at(8), "nd_db");
  if (!f[9].text.empty()) g.nominal_vd = parse_number(f[9].text, at(9), "vd_db");
  return g;
}

bool maker_in(std::string_view maker, std::span<const std::string> order) {
  if (order.empty()) return true;
  return std::any_of(order.begin(), order.end(), [&](const std::string& m) { return equal_ignoring_case(m, maker); });
}

std::string join(std::span<const std::string> items) {
  std::string s;
  for (size_t i = 0; i < items.size(); ++i) s += (i ? ", " : "") + items[i];
  return s;
}

// n² from the formula; λ in µm (refractiveindex.info "Dispersion formulas").
double index_squared(int formula, std::span<const double> c, double um) {
  const double l2 = um * um;
  double n2;
  if (formula == 2) {
    // Sellmeier-2: n² − 1 = C1 + Σ C_2k λ² / (λ² − C_2k+1), poles already in µm².
    n2 = 1.0 + c[0];
    for (size_t k = 1; k + 1 < c.size(); k += 2) n2 += c[k] * l2 / (l2 - c[k + 1]);
  } else {
    // Polynomial: n² = C1 + Σ C_2k λ^C_2k+1 (Schott/Laurent and its extended forms).
    n2 = c[0];
    for (size_t k = 1; k + 1 < c.size(); k += 2) n2 += c[k] * std::pow(um, c[k + 1]);
  }
  return n2;
}

// x = 1/λ² in µm⁻², the variable of the Cauchy model.
double inverse_square_um(double wavelength_nm) {
  const double um = wavelength_nm * 1e-3;
  return 1.0 / (um * um);
}

}  // namespace

double catalogue_glass_index(const CatalogueGlass& glass, double wavelength_nm) {
  return std::sqrt(index_squared(glass.formula, glass.coefficients, wavelength_nm * 1e-3));
}

GlassCatalogue GlassCatalogue::parse(std::string_view text, const std::string& path) {
  GlassCatalogue cat;
  cat.m_path = path;
  int line_number = 0;
  size_t pos = 0;
  bool header_seen = false;
  while (pos < text.size()) {
    size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line.empty()) continue;
    const std::vector<Field> fields = split_tabs(line);
    if (!header_seen) {
      for (int i = 0; i < kColumnCount; ++i)
        if (size_t(i) >= fields.size() || fields[size_t(i)].text != kColumns[i])
          throw InputError({path, line_number, i < int(fields.size()) ? fields[size_t(i)].column : 0},
                           std::string("expected the header column '") + kColumns[i] + "'");
      if (fields.size() != size_t(kColumnCount))
        throw InputError({path, line_number, fields[kColumnCount].column}, "unexpected header column after source_path");
      header_seen = true;
      continue;
    }
    if (fields.size() != size_t(kColumnCount))
      throw InputError({path, line_number, 0}, "expected " + std::to_string(kColumnCount) +
                                                   " tab-separated columns, found " + std::to_string(fields.size()));
    CatalogueGlass g = parse_row(fields, path, line_number);
    if (const CatalogueGlass* twin = cat.find(g.maker, g.name))
      throw InputError({path, line_number, 1}, g.label() + " is listed twice (first on line " +
                                                   std::to_string(twin->source_line) + ")");
    cat.m_glasses.push_back(std::move(g));
  }
  if (!header_seen) throw InputError({path, 0, 0}, "empty glass catalogue (no header line)");
  return cat;
}

GlassCatalogue GlassCatalogue::load(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError({path, 0, 0}, "cannot open the glass catalogue");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw InputError({path, 0, 0}, "cannot read the glass catalogue");
  return parse(text.str(), path);
}

std::vector<std::string> GlassCatalogue::makers() const {
  std::vector<std::string> out;
  for (const CatalogueGlass& g : m_glasses)
    if (std::find(out.begin(), out.end(), g.maker) == out.end()) out.push_back(g.maker);
  return out;
}

const CatalogueGlass* GlassCatalogue::find(std::string_view maker, std::string_view name) const {
  for (const CatalogueGlass& g : m_glasses)
    if (equal_ignoring_case(g.maker, maker) && equal_ignoring_case(g.name, name)) return &g;
  return nullptr;
}

const CatalogueGlass& GlassCatalogue::lookup(std::string_view name, std::span<const std::string> maker_order,
                                             const FileLoc& where) const {
  const std::vector<std::string> order = maker_order.empty() ? makers() : std::vector<std::string>(maker_order.begin(), maker_order.end());
  for (const std::string& maker : order)
    if (const CatalogueGlass* g = find(maker, name)) return *g;
  const std::vector<std::string> closest = closest_names(name, maker_order);
  // quote_input: a name may hold any byte (a JSON "\u0000" would cut the message short).
  std::string message = "unknown glass " + quote_input(name) + " (not among the " + join(order) + " glasses of " +
                        m_path + ")";
  if (!closest.empty()) message += "; closest: " + join(closest);
  throw InputError(where, message);
}

std::vector<std::string> GlassCatalogue::closest_names(std::string_view name, std::span<const std::string> maker_order,
                                                       size_t count) const {
  std::vector<std::pair<size_t, size_t>> ranked;  // (distance, index): a stable order for ties
  for (size_t i = 0; i < m_glasses.size(); ++i)
    if (maker_in(m_glasses[i].maker, maker_order)) ranked.push_back({edit_distance(name, m_glasses[i].name), i});
  const size_t n = std::min(count, ranked.size());
  std::partial_sort(ranked.begin(), ranked.begin() + std::ptrdiff_t(n), ranked.end());
  std::vector<std::string> out;
  for (size_t k = 0; k < n; ++k) out.push_back(m_glasses[ranked[k].second].label());
  return out;
}

const GlassCatalogue& shipped_glass_catalogue() {
  // Loaded on first use; a failure is rethrown to every caller (call_once retries on throw).
  static std::once_flag once;
  static GlassCatalogue catalogue;
  std::call_once(once, [] {
    catalogue = GlassCatalogue::load((std::filesystem::path(shipped_lens_directory()) / "glass" / "catalog.tsv").string());
  });
  return catalogue;
}

double normal_line_partial_dispersion(double vd) { return 0.6438 - 0.001682 * vd; }

Medium Medium::constant(double n) {
  Medium m;
  m.m_nd = n;
  return m;
}

// The AbbeModel: n(λ) = nd + B (x − x_d) + C (x² − x_d²) with x = 1/λ² (a Cauchy series to
// λ⁻⁴). Exactly nd at the d line (both brackets vanish), and B, C solve
//   B (x_F − x_C) + C (x_F² − x_C²) = (nd − 1) / Vd           (nF − nC)
//   B (x_g − x_F) + C (x_g² − x_F²) = P_gF (nd − 1) / Vd      (ng − nF, normal line)
// A two-term Cauchy series (C = 0) would give every glass the same partial dispersion
// (about 0.54), so any achromat made of them would have no secondary spectrum.
Medium Medium::from_abbe(double nd, double vd, const FileLoc& where) {
  if (!(nd > 1) || !std::isfinite(nd)) throw InputError(where, "an index with an Abbe number must exceed 1, found " + format_number(nd));
  if (!(vd > 0) || !std::isfinite(vd)) throw InputError(where, "Abbe number must be positive, found " + format_number(vd));
  const double xd = inverse_square_um(kWavelengthD_nm), xf = inverse_square_um(kWavelengthF_nm);
  const double xc = inverse_square_um(kWavelengthC_nm), xg = inverse_square_um(kWavelengthG_nm);
  const double dfc = (nd - 1.0) / vd;
  const double dgf = normal_line_partial_dispersion(vd) * dfc;
  const double a11 = xf - xc, a12 = xf * xf - xc * xc, a21 = xg - xf, a22 = xg * xg - xf * xf;
  const double det = a11 * a22 - a12 * a21;
  Medium m;
  m.m_kind = Kind::AbbeModel;
  m.m_nd = nd;
  m.m_vd = vd;
  m.m_count = 3;
  m.m_c[0] = xd;
  m.m_c[1] = (dfc * a22 - a12 * dgf) / det;
  m.m_c[2] = (a11 * dgf - a21 * dfc) / det;
  return m;
}

Medium Medium::from_glass(const CatalogueGlass& glass, const FileLoc& where) {
  if (glass.coefficients.size() > size_t(kMaxCoefficients))
    throw InputError(where, glass.label() + " has " + std::to_string(glass.coefficients.size()) +
                                " dispersion coefficients; at most " + std::to_string(kMaxCoefficients) + " are supported");
  Medium m;
  m.m_kind = Kind::Catalogue;
  m.m_formula = glass.formula;
  m.m_count = int(glass.coefficients.size());
  std::copy(glass.coefficients.begin(), glass.coefficients.end(), m.m_c.begin());
  m.m_label = glass.label();
  m.m_nd = m.index_at(kWavelengthD_nm);
  return m;
}

double Medium::index_at(double wavelength_nm) const {
  switch (m_kind) {
    case Kind::Constant: return m_nd;
    case Kind::AbbeModel: {
      const double x = inverse_square_um(wavelength_nm), xd = m_c[0];
      return m_nd + m_c[1] * (x - xd) + m_c[2] * (x * x - xd * xd);
    }
    case Kind::Catalogue:
      return std::sqrt(index_squared(m_formula, std::span(m_c.data(), size_t(m_count)), wavelength_nm * 1e-3));
  }
  return m_nd;
}

std::optional<double> Medium::abbe_number() const {
  switch (m_kind) {
    case Kind::Constant: return std::nullopt;
    case Kind::AbbeModel: return m_vd;
    case Kind::Catalogue: return (m_nd - 1.0) / (index_at(kWavelengthF_nm) - index_at(kWavelengthC_nm));
  }
  return std::nullopt;
}

bool Medium::operator==(const Medium& o) const {
  return m_kind == o.m_kind && m_nd == o.m_nd && m_vd == o.m_vd && m_formula == o.m_formula && m_count == o.m_count &&
         m_c == o.m_c && m_label == o.m_label;
}

}  // namespace lr
