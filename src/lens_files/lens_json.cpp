// JSON lens files through nlohmann::json (lens_json.h, lenses/FORMAT.md "JSON").
#include "lens_files/lens_json.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cctype>
#include <filesystem>
#include <sstream>
#include <string_view>
#include <vector>

#include "core/error.h"
#include "lens_files/lens_checks.h"
#include "optics/glass.h"

namespace lr {
namespace {

using nlohmann::json;

constexpr const char* kFormatTag = "lensrender-lens";
constexpr int kVersion = 1;

// 1-based line and column of a byte offset.
FileLoc location_of(const std::string& path, std::string_view text, size_t offset) {
  int line = 1, column = 1;
  for (size_t i = 0; i < std::min(offset, text.size()); ++i) {
    if (text[i] == '\n') ++line, column = 1;
    else ++column;
  }
  return {path, line, column};
}

// Where the value at a JSON pointer of the reader's own ("/surfaces/3/ior": object keys and
// array indices, no escapes) starts in text that has parsed, by a walk over the JSON grammar
// (RFC 8259): nlohmann::json 3.11 keeps no positions, and messages should name the line.
// npos where the pointer names nothing (or a key written with escapes).
class PointerLocator {
 public:
  explicit PointerLocator(std::string_view text) : m_text(text) {}

  size_t find(std::string_view pointer) {
    m_i = 0;
    while (!pointer.empty()) {
      pointer.remove_prefix(1);  // the '/'
      const size_t slash = pointer.find('/');
      const std::string_view token = pointer.substr(0, slash);
      pointer = slash == std::string_view::npos ? std::string_view{} : pointer.substr(slash);
      if (!enter(token)) return std::string_view::npos;
    }
    skip_space();
    return m_i;
  }

 private:
  char at() const { return m_i < m_text.size() ? m_text[m_i] : '\0'; }
  void skip_space() {
    while (at() == ' ' || at() == '\t' || at() == '\n' || at() == '\r') ++m_i;
  }
  // At a '"': the string's raw contents; m_i then follows the closing quote.
  std::string_view string_token() {
    const size_t start = ++m_i;
    while (m_i < m_text.size() && m_text[m_i] != '"') m_i += m_text[m_i] == '\\' ? 2 : 1;
    const std::string_view s = m_text.substr(start, std::min(m_i, m_text.size()) - start);
    ++m_i;
    return s;
  }
  void skip_value() {
    skip_space();
    if (at() == '"') {
      string_token();
    } else if (at() == '{' || at() == '[') {
      int depth = 0;
      do {
        if (at() == '"') {
          string_token();
          continue;
        }
        depth += (at() == '{' || at() == '[') ? 1 : (at() == '}' || at() == ']') ? -1 : 0;
        ++m_i;
      } while (depth > 0 && m_i < m_text.size());
    } else {
      while (m_i < m_text.size() && std::string_view(",]} \t\r\n").find(at()) == std::string_view::npos) ++m_i;
    }
  }
  // From the value at m_i to its member or element `token`.
  bool enter(std::string_view token) {
    skip_space();
    if (at() == '{') {
      ++m_i;
      for (;;) {
        skip_space();
        if (at() != '"') return false;
        const std::string_view key = string_token();
        skip_space();
        ++m_i;  // the ':'
        if (key == token) return true;
        skip_value();
        skip_space();
        if (at() != ',') return false;
        ++m_i;
      }
    }
    if (at() == '[') {
      ++m_i;
      size_t index = 0;
      for (const char c : token) {
        if (c < '0' || c > '9') return false;
        index = index * 10 + size_t(c - '0');
      }
      for (size_t k = 0; k < index; ++k) {
        skip_value();
        skip_space();
        if (at() != ',') return false;
        ++m_i;
      }
      skip_space();
      return at() != ']';
    }
    return false;
  }

  std::string_view m_text;
  size_t m_i = 0;
};

class Reader {
 public:
  Reader(const std::string& path, std::string_view text) : m_path(path), m_text(text) {}

  // path:line:column of the value at a JSON pointer (path alone where it cannot be found).
  FileLoc locate(const std::string& where) const {
    const size_t offset = PointerLocator(m_text).find(where);
    return offset == std::string_view::npos ? FileLoc{m_path, 0, 0} : location_of(m_path, m_text, offset);
  }
  [[noreturn]] void fail(const std::string& where, const std::string& message) const {
    throw InputError(locate(where), where.empty() ? message : where + ": " + message);
  }
  // The surfaces' locations, for check_lens_rows.
  std::vector<SurfaceSource> surface_sources(size_t count) const {
    std::vector<SurfaceSource> sources;
    for (size_t i = 0; i < count; ++i) {
      const FileLoc at = locate("/surfaces/" + std::to_string(i));
      sources.push_back({at, at, at, at, at});
    }
    return sources;
  }

  const json& member(const json& object, const std::string& where, const char* key) const {
    const auto it = object.find(key);
    if (it == object.end()) fail(where, std::string("missing \"") + key + "\"");
    return *it;
  }
  double number(const json& value, const std::string& where) const {
    if (!value.is_number()) fail(where, "expected a number, found " + value.dump());
    const double v = value.get<double>();
    if (!std::isfinite(v)) fail(where, "expected a finite number");
    return v;
  }
  // Keys not in `known` are errors (a misspelt key would otherwise be silently ignored).
  void check_keys(const json& object, const std::string& where, std::initializer_list<const char*> known) const {
    for (const auto& [key, value] : object.items()) {
      bool found = false;
      for (const char* k : known) found |= key == k;
      if (!found) fail(where + "/" + key, "unknown key");
    }
  }

 private:
  std::string m_path;
  std::string_view m_text;
};

bool same_ignoring_case(std::string_view a, std::string_view b) {
  return std::equal(a.begin(), a.end(), b.begin(), b.end(),
                    [](char x, char y) { return std::toupper((unsigned char)x) == std::toupper((unsigned char)y); });
}

std::string shortest(double v, int digits) {
  std::ostringstream out;
  out.precision(digits);
  out << v;
  return out.str();
}

// "glass" (and optionally "glass_catalog", the maker) names a catalogue glass: the medium
// behind disperses by the maker's formula, and nd and Vd come from it. "ior" and
// "abbe_number" may accompany it (lens convert writes them, to be read by eye) but must then
// be the glass's own, to the catalogue's 4 and 1 decimals, so that a file cannot say two things.
void read_catalogue_glass(const Reader& r, const json& s, const std::string& where, LensSurfaceSpec& spec) {
  if (!s["glass"].is_string()) r.fail(where + "/glass", "expected a glass name");
  const GlassCatalogue& catalogue = shipped_glass_catalogue();
  std::vector<std::string> makers;
  if (s.contains("glass_catalog")) {
    const json& maker = s["glass_catalog"];
    for (const std::string& known : catalogue.makers())
      if (maker.is_string() && same_ignoring_case(maker.get<std::string>(), known)) makers.push_back(known);
    if (makers.empty()) {
      std::string list;
      for (const std::string& known : catalogue.makers()) list += (list.empty() ? "" : ", ") + known;
      r.fail(where + "/glass_catalog", "expected one of the catalogue's makers (" + list + "), found " + maker.dump());
    }
  }
  const CatalogueGlass& glass = catalogue.lookup(s["glass"].get<std::string>(), makers, r.locate(where + "/glass"));
  const Medium medium = Medium::from_glass(glass, r.locate(where + "/glass"));
  spec.glass = glass;
  spec.glass_name = glass.name;
  spec.ior = medium.nd();
  spec.abbe_number = medium.abbe_number();
  if (s.contains("ior")) {
    const double ior = r.number(s["ior"], where + "/ior");
    if (!(std::abs(ior - spec.ior) <= 5e-5))
      r.fail(where + "/ior", "is not the nd of " + glass.label() + " (" + shortest(spec.ior, 6) +
                                 "); give the glass or the index, or both the same");
  }
  if (s.contains("abbe_number")) {
    const double vd = r.number(s["abbe_number"], where + "/abbe_number");
    if (!(std::abs(vd - *spec.abbe_number) <= 0.05))
      r.fail(where + "/abbe_number", "is not the Vd of " + glass.label() + " (" + shortest(*spec.abbe_number, 4) +
                                         "); give the glass or the Abbe number, or both the same");
  }
}

LensPrescription read_lensrender(const json& root, const std::string& path, std::string_view text) {
  const Reader r(path, text);
  r.check_keys(root, "", {"format", "version", "name", "nominal_focal_length_mm", "comments", "surfaces"});
  const json& version = r.member(root, "", "version");
  if (!version.is_number_integer() || version.get<int>() != kVersion)
    r.fail("/version", "expected version " + std::to_string(kVersion) + ", found " + version.dump());
  LensPrescription lens;
  lens.path = path;
  lens.format = LensFileFormat::Json;
  if (const auto it = root.find("name"); it != root.end()) {
    if (!it->is_string()) r.fail("/name", "expected a string");
    lens.name = it->get<std::string>();
  }
  if (const auto it = root.find("nominal_focal_length_mm"); it != root.end())
    lens.nominal_focal_length_mm = r.number(*it, "/nominal_focal_length_mm");
  if (const auto it = root.find("comments"); it != root.end()) {
    if (!it->is_array()) r.fail("/comments", "expected an array of strings");
    for (size_t i = 0; i < it->size(); ++i) {
      if (!(*it)[i].is_string()) r.fail("/comments/" + std::to_string(i), "expected a string");
      lens.comments.push_back((*it)[i].get<std::string>());
    }
  }
  const json& surfaces = r.member(root, "", "surfaces");
  if (!surfaces.is_array() || surfaces.empty()) r.fail("/surfaces", "expected a non-empty array of surfaces");
  for (size_t i = 0; i < surfaces.size(); ++i) {
    const std::string where = "/surfaces/" + std::to_string(i);
    const json& s = surfaces[i];
    if (!s.is_object()) r.fail(where, "expected an object");
    r.check_keys(s, where, {"radius_mm", "curvature_per_mm", "thickness_mm", "ior", "abbe_number", "glass",
                            "glass_catalog", "semi_aperture_mm", "stop", "conic", "asphere_coefficients"});
    LensSurfaceSpec spec;
    spec.source_line = int(i) + 1;
    const bool has_radius = s.contains("radius_mm"), has_curvature = s.contains("curvature_per_mm");
    if (has_radius == has_curvature) r.fail(where, "give exactly one of \"radius_mm\" and \"curvature_per_mm\"");
    if (has_radius) {
      spec.radius_mm = r.number(s["radius_mm"], where + "/radius_mm");
    } else {
      const double c = r.number(s["curvature_per_mm"], where + "/curvature_per_mm");
      spec.radius_mm = c == 0 ? 0.0 : 1.0 / c;
    }
    spec.thickness_mm = r.number(r.member(s, where, "thickness_mm"), where + "/thickness_mm");
    if (s.contains("glass")) read_catalogue_glass(r, s, where, spec);
    else if (s.contains("glass_catalog")) r.fail(where + "/glass_catalog", "only with \"glass\" (the glass's name)");
    if (!spec.glass) {
      spec.ior = r.number(r.member(s, where, "ior"), where + "/ior");
      if (s.contains("abbe_number")) spec.abbe_number = r.number(s["abbe_number"], where + "/abbe_number");
    }
    spec.aperture_diameter_mm = 2 * r.number(r.member(s, where, "semi_aperture_mm"), where + "/semi_aperture_mm");
    if (s.contains("stop")) {
      if (!s["stop"].is_boolean()) r.fail(where + "/stop", "expected true or false");
      spec.is_stop = s["stop"].get<bool>();
    }
    if (s.contains("conic")) spec.conic = r.number(s["conic"], where + "/conic");
    if (s.contains("asphere_coefficients")) {
      const json& a = s["asphere_coefficients"];
      if (!a.is_array() || a.size() > spec.asphere_coefficients.size())
        r.fail(where + "/asphere_coefficients", "expected an array of up to 8 numbers (A2, A4, ..., A16)");
      for (size_t k = 0; k < a.size(); ++k)
        spec.asphere_coefficients[k] = r.number(a[k], where + "/asphere_coefficients/" + std::to_string(k));
    }
    lens.surfaces.push_back(spec);
  }
  check_lens_rows(lens, r.surface_sources(lens.surfaces.size()), StopRule::Flagged);
  return lens;
}

// ISET3d's lens JSON (isetlens lensC.fileWrite, read by ISET's pbrt-v4 omni camera): rows as
// in a pbrt table, radius 0 = the stop, ior of the medium behind, lengths in mm.
LensPrescription read_iset(const json& root, const std::string& path, std::string_view text) {
  const Reader r(path, text);
  LensPrescription lens;
  lens.path = path;
  lens.format = LensFileFormat::IsetJson;
  if (const auto it = root.find("name"); it != root.end() && it->is_string()) lens.name = it->get<std::string>();
  if (const auto it = root.find("description"); it != root.end() && it->is_string())
    lens.comments.push_back(" " + it->get<std::string>());
  const json& surfaces = r.member(root, "", "surfaces");
  if (!surfaces.is_array() || surfaces.empty()) r.fail("/surfaces", "expected a non-empty array of surfaces");
  for (size_t i = 0; i < surfaces.size(); ++i) {
    const std::string where = "/surfaces/" + std::to_string(i);
    const json& s = surfaces[i];
    if (!s.is_object()) r.fail(where, "expected an object");
    LensSurfaceSpec spec;
    spec.source_line = int(i) + 1;
    spec.radius_mm = r.number(r.member(s, where, "radius"), where + "/radius");
    spec.thickness_mm = r.number(r.member(s, where, "thickness"), where + "/thickness");
    spec.ior = r.number(r.member(s, where, "ior"), where + "/ior");
    const json& a = r.member(s, where, "semi_aperture");
    double semi = 0;
    if (a.is_array()) {
      if (a.size() != 2 || r.number(a[0], where + "/semi_aperture/0") != r.number(a[1], where + "/semi_aperture/1"))
        r.fail(where + "/semi_aperture", "an elliptical aperture is not supported (the two semi-apertures differ)");
      semi = a[0].get<double>();
    } else {
      semi = r.number(a, where + "/semi_aperture");
    }
    spec.aperture_diameter_mm = 2 * semi;
    if (const auto it = s.find("conic_constant"); it != s.end()) {
      const json& k = *it;
      if (k.is_array()) {
        if (k.size() != 2 || r.number(k[0], where + "/conic_constant/0") != r.number(k[1], where + "/conic_constant/1"))
          r.fail(where + "/conic_constant", "a biconic surface is not supported (the two conic constants differ)");
        spec.conic = k[0].get<double>();
      } else {
        spec.conic = r.number(k, where + "/conic_constant");
      }
    }
    if (const auto it = s.find("transform"); it != s.end() && !it->is_null()) {
      const json& t = *it;
      bool identity = t.is_array() && t.size() == 4;
      for (size_t row = 0; identity && row < 4; ++row) {
        identity = t[row].is_array() && t[row].size() == 4;
        for (size_t col = 0; identity && col < 4; ++col)
          identity = t[row][col].is_number() && t[row][col].get<double>() == (row == col ? 1.0 : 0.0);
      }
      if (!identity) r.fail(where + "/transform", "a tilted or decentred surface is not supported");
    }
    lens.surfaces.push_back(spec);
  }
  check_lens_rows(lens, r.surface_sources(lens.surfaces.size()), StopRule::FlatRow);
  return lens;
}

}  // namespace

LensPrescription parse_lens_json(std::string_view text, const std::string& path) {
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  json root;
  try {
    root = json::parse(text.begin(), text.end());
  } catch (const json::parse_error& e) {
    // e.byte is 1-based, the character after the error.
    const FileLoc at = location_of(path, text, e.byte == 0 ? 0 : e.byte - 1);
    std::string what = e.what();
    const size_t colon = what.find(": ", what.find("parse error"));
    throw InputError(at, "invalid JSON: " + (colon == std::string::npos ? what : what.substr(colon + 2)));
  } catch (const json::out_of_range& e) {
    // A number beyond a double's range (1e999): nlohmann names the token, not its place.
    const std::string what = e.what();
    const size_t open = what.find('\''), close = what.rfind('\'');
    const std::string token = open != std::string::npos && close > open ? what.substr(open + 1, close - open - 1) : "";
    const size_t at = token.empty() ? std::string_view::npos : text.find(token);
    throw InputError(at == std::string_view::npos ? FileLoc{path} : location_of(path, text, at),
                     "invalid JSON: a number out of range" + (token.empty() ? std::string() : " (" + token + ")"));
  }
  if (!root.is_object()) throw InputError({path, 1, 1}, "expected a JSON object with \"surfaces\"");
  LensPrescription lens;
  if (const auto it = root.find("format"); it != root.end()) {
    if (!it->is_string() || it->get<std::string>() != kFormatTag)
      Reader(path, text).fail("/format", "expected \"" + std::string(kFormatTag) + "\", found " + it->dump());
    lens = read_lensrender(root, path, text);
  } else {
    lens = read_iset(root, path, text);
  }
  if (lens.name.empty()) lens.name = std::filesystem::path(path).stem().string();
  return lens;
}

std::string write_lens_json(const LensPrescription& lens) {
  json root = json::object();
  root["format"] = kFormatTag;
  root["version"] = kVersion;
  root["name"] = lens.name;
  if (lens.nominal_focal_length_mm) root["nominal_focal_length_mm"] = *lens.nominal_focal_length_mm;
  if (!lens.comments.empty()) root["comments"] = lens.comments;
  json surfaces = json::array();
  for (const LensSurfaceSpec& s : lens.surfaces) {
    json j = json::object();
    j["radius_mm"] = s.radius_mm;
    j["thickness_mm"] = s.thickness_mm;
    j["ior"] = s.ior;
    if (s.abbe_number) j["abbe_number"] = *s.abbe_number;
    if (s.glass) {
      j["glass"] = s.glass->name;
      j["glass_catalog"] = s.glass->maker;
    }
    j["semi_aperture_mm"] = 0.5 * s.aperture_diameter_mm;
    if (s.is_stop) j["stop"] = true;
    if (s.conic != 0) j["conic"] = s.conic;
    size_t last = s.asphere_coefficients.size();
    while (last > 0 && s.asphere_coefficients[last - 1] == 0) --last;
    if (last > 0)
      j["asphere_coefficients"] = std::vector<double>(s.asphere_coefficients.begin(), s.asphere_coefficients.begin() + last);
    surfaces.push_back(std::move(j));
  }
  root["surfaces"] = std::move(surfaces);
  // nlohmann writes doubles with the shortest digits that read back to the same value.
  return root.dump(2) + "\n";
}

}  // namespace lr
