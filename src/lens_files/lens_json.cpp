// JSON lens files through nlohmann::json (lens_json.h, lenses/FORMAT.md "JSON").
#include "lens_files/lens_json.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cctype>
#include <cstdint>
#include <filesystem>
#include <set>
#include <sstream>
#include <string_view>
#include <vector>

#include "core/error.h"
#include "lens_files/coating_json.h"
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

// Line and column of many offsets in one text: the line starts once, then a binary search
// per offset (the reader locates every surface; a scan per surface was quadratic, issue 25).
class LineIndex {
 public:
  explicit LineIndex(std::string_view text) {
    m_starts.push_back(0);
    for (size_t i = 0; i < text.size(); ++i)
      if (text[i] == '\n') m_starts.push_back(i + 1);
  }
  FileLoc at(const std::string& path, size_t offset) const {
    const size_t line = size_t(std::upper_bound(m_starts.begin(), m_starts.end(), offset) - m_starts.begin());
    return {path, int(line), int(offset - m_starts[line - 1]) + 1};
  }

 private:
  std::vector<size_t> m_starts;
};

// The deepest nesting of arrays and objects a lens file may have. A lens needs 5 (an ISET
// transform row inside a surface inside "surfaces"); nlohmann's dump() and the destructor
// of a json value recurse once per level, and 80,000 levels overflowed the stack (issue 25),
// so the nesting is bounded before anything is parsed.
constexpr size_t kMaxJsonDepth = 64;

// One pass over the raw text before it is parsed: throws at the bracket that nests deeper
// than kMaxJsonDepth, and returns the offset and name of the first key that repeats a key
// of its own object (npos if none). nlohmann keeps the last of two equal keys without a
// word, so a file could say two things (FORMAT.md "JSON"); the caller reports the repeat
// only once the text has parsed, so that a syntax error keeps its own message. Keys are
// compared decoded (\u0061 is "a").
struct RepeatedKey {
  size_t offset = std::string_view::npos;
  std::string key;
};
RepeatedKey scan_json_structure(std::string_view text, const std::string& path) {
  struct Level {
    bool object = false;
    bool expect_key = false;
    std::set<std::string, std::less<>> keys;
  };
  std::vector<Level> levels;
  RepeatedKey repeated;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '"') {
      const size_t start = i++;
      bool escaped = false;
      while (i < text.size() && text[i] != '"') {
        escaped |= text[i] == '\\';
        i += text[i] == '\\' ? 2 : 1;
      }
      if (levels.empty() || !levels.back().object || !levels.back().expect_key) continue;
      levels.back().expect_key = false;
      std::string key(text.substr(start + 1, std::min(i, text.size()) - start - 1));
      if (escaped) {
        // An invalid escape is the parser's to report.
        const json decoded = json::parse("\"" + key + "\"", nullptr, false);
        if (!decoded.is_string()) continue;
        key = decoded.get<std::string>();
      }
      if (!levels.back().keys.insert(key).second && repeated.offset == std::string_view::npos)
        repeated = {start, std::move(key)};
    } else if (c == '{' || c == '[') {
      if (levels.size() == kMaxJsonDepth)
        throw InputError(location_of(path, text, i),
                         "invalid JSON: nested deeper than " + std::to_string(kMaxJsonDepth) + " arrays and objects");
      levels.push_back({.object = c == '{', .expect_key = c == '{', .keys = {}});
    } else if ((c == '}' || c == ']') && !levels.empty()) {
      levels.pop_back();
    } else if (c == ',' && !levels.empty() && levels.back().object) {
      levels.back().expect_key = true;
    }
  }
  return repeated;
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
  // Where each element of the array at `pointer` starts, in one walk.
  std::vector<size_t> element_offsets(std::string_view pointer) {
    std::vector<size_t> offsets;
    if (find(pointer) == std::string_view::npos || at() != '[') return offsets;
    ++m_i;
    for (;;) {
      skip_space();
      if (at() == ']' || m_i >= m_text.size()) return offsets;
      offsets.push_back(m_i);
      skip_value();
      skip_space();
      if (at() != ',') return offsets;
      ++m_i;
    }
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
  Reader(const std::string& path, std::string_view text) : m_path(path), m_text(text), m_lines(text) {}

  // path:line:column of the value at a JSON pointer (path alone where it cannot be found).
  FileLoc locate(const std::string& where) const {
    const size_t offset = PointerLocator(m_text).find(where);
    return offset == std::string_view::npos ? FileLoc{m_path, 0, 0} : m_lines.at(m_path, offset);
  }
  [[noreturn]] void fail(const std::string& where, const std::string& message) const {
    throw InputError(locate(where), where.empty() ? message : where + ": " + message);
  }
  // Where each surface object starts (count of them, from the parsed array), in linear time.
  std::vector<FileLoc> surface_locations(size_t count) const {
    const std::vector<size_t> offsets = PointerLocator(m_text).element_offsets("/surfaces");
    // A key written with escapes ("surf\u0061ces") is not found: the path alone then.
    if (offsets.size() != count) return std::vector<FileLoc>(count, FileLoc{m_path, 0, 0});
    std::vector<FileLoc> locations;
    for (const size_t offset : offsets) locations.push_back(m_lines.at(m_path, offset));
    return locations;
  }
  // Bounds the work per surface before any is done (issue 25).
  void check_surfaces(const json& surfaces) const {
    if (!surfaces.is_array() || surfaces.empty()) fail("/surfaces", "expected a non-empty array of surfaces");
    check_surface_count(surfaces.size(), locate("/surfaces"));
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
  // Keys not in `known`: one warning each ("path:line:col: ...") into `warnings`.
  void warn_unknown_keys(const json& object, const std::string& where, std::initializer_list<const char*> known,
                         std::vector<std::string>& warnings) const {
    for (const auto& [key, value] : object.items()) {
      bool found = false;
      for (const char* k : known) found |= key == k;
      if (!found)
        warnings.push_back(locate(where + "/" + key).to_string() + ": " + where + "/" + printable_message(key, 60) +
                           ": unknown key of an ISET lens, ignored");
    }
  }
  // Keys not in `known` are errors (a misspelt key would otherwise be silently ignored).
  void check_keys(const json& object, const std::string& where, std::initializer_list<const char*> known) const {
    for (const auto& [key, value] : object.items()) {
      bool found = false;
      for (const char* k : known) found |= key == k;
      // A key may hold any byte (\u0000 would cut what() short): escaped for the message.
      if (!found) throw InputError(locate(where + "/" + key), where + "/" + printable_message(key, 60) + ": unknown key");
    }
  }

 private:
  std::string m_path;
  std::string_view m_text;
  LineIndex m_lines;
};

// The rows' locations for check_lens_rows: a JSON surface is one object, so every value
// of it is reported where the object starts.
std::vector<SurfaceSource> surface_sources(const std::vector<FileLoc>& locations) {
  std::vector<SurfaceSource> sources;
  for (const FileLoc& at : locations) sources.push_back({at, at, at, at, at});
  return sources;
}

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
  // get<int>() would wrap 4294967297 to 1 (issue 27).
  if (!version.is_number_integer() || version.get<std::int64_t>() != kVersion || version.get<std::uint64_t>() != kVersion)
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
  r.check_surfaces(surfaces);
  const std::vector<FileLoc> locations = r.surface_locations(surfaces.size());
  for (size_t i = 0; i < surfaces.size(); ++i) {
    const std::string where = "/surfaces/" + std::to_string(i);
    const json& s = surfaces[i];
    if (!s.is_object()) r.fail(where, "expected an object");
    r.check_keys(s, where, {"radius_mm", "curvature_per_mm", "thickness_mm", "ior", "abbe_number", "glass",
                            "glass_catalog", "semi_aperture_mm", "stop", "conic", "asphere_coefficients",
                            "coating"});
    LensSurfaceSpec spec;
    spec.source_line = locations[i].line;  // where the surface's object starts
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
    if (s.contains("coating"))
      spec.coating = coating_from_json(s["coating"], where + "/coating",
                                       [&](const std::string& at, const std::string& m) { r.fail(at, m); });
    if (s.contains("asphere_coefficients")) {
      const json& a = s["asphere_coefficients"];
      if (!a.is_array() || a.size() > spec.asphere_coefficients.size())
        r.fail(where + "/asphere_coefficients", "expected an array of up to 8 numbers (A2, A4, ..., A16)");
      for (size_t k = 0; k < a.size(); ++k)
        spec.asphere_coefficients[k] = r.number(a[k], where + "/asphere_coefficients/" + std::to_string(k));
    }
    lens.surfaces.push_back(spec);
  }
  check_lens_rows(lens, surface_sources(locations), StopRule::Flagged);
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
  // isetlens' lensC.fileWrite also writes "type" (the kind of lens) and, for a light-field
  // camera, "microlens" and "offsets" (which this reader does not model); anything else is
  // a key that the ISET format does not have, perhaps a lensrender key in a file without
  // "format": it is ignored, with a warning.
  r.warn_unknown_keys(root, "", {"name", "description", "type", "surfaces"}, lens.warnings);
  const json& surfaces = r.member(root, "", "surfaces");
  r.check_surfaces(surfaces);
  const std::vector<FileLoc> locations = r.surface_locations(surfaces.size());
  for (size_t i = 0; i < surfaces.size(); ++i) {
    const std::string where = "/surfaces/" + std::to_string(i);
    const json& s = surfaces[i];
    if (!s.is_object()) r.fail(where, "expected an object");
    r.warn_unknown_keys(s, where, {"radius", "thickness", "ior", "semi_aperture", "conic_constant", "transform"},
                        lens.warnings);
    LensSurfaceSpec spec;
    spec.source_line = locations[i].line;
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
  check_lens_rows(lens, surface_sources(locations), StopRule::FlatRow);
  if (lens.stop_index < 0)
    r.fail("/surfaces", "no aperture stop (ISET marks it with a surface of radius 0)");
  return lens;
}

}  // namespace

LensPrescription parse_lens_json(std::string_view text, const std::string& path) {
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  const RepeatedKey repeated = scan_json_structure(text, path);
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
  if (repeated.offset != std::string_view::npos)
    throw InputError(location_of(path, text, repeated.offset),
                     "the key " + quote_input(repeated.key) + " appears twice in one object (JSON keeps only one)");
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
    if (s.coating) j["coating"] = coating_to_json(*s.coating);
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
