// Sequential Zemax .zmx reader (zemax_file.h). The keyword meanings follow the Zemax
// OpticStudio file as written by the program (lenses/FORMAT.md lists what is read and what
// is refused); every value keeps its line for messages.
#include "lens_files/zemax_file.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <map>
#include <numbers>
#include <set>
#include <sstream>

#include "core/error.h"
#include "lens_files/lens_checks.h"
#include "lens_files/lens_text.h"
#include "optics/surface.h"

namespace lr {

std::string decode_lens_file_text(std::string_view bytes) {
  std::string out;
  if (bytes.size() >= 2 && static_cast<unsigned char>(bytes[0]) == 0xFF && static_cast<unsigned char>(bytes[1]) == 0xFE) {
    out.reserve(bytes.size() / 2);
    for (size_t i = 2; i + 1 < bytes.size(); i += 2) {
      uint32_t u = static_cast<unsigned char>(bytes[i]) | (uint32_t(static_cast<unsigned char>(bytes[i + 1])) << 8);
      if (u >= 0xD800 && u < 0xDC00 && i + 3 < bytes.size()) {  // surrogate pair
        const uint32_t lo = static_cast<unsigned char>(bytes[i + 2]) | (uint32_t(static_cast<unsigned char>(bytes[i + 3])) << 8);
        if (lo >= 0xDC00 && lo < 0xE000) {
          u = 0x10000 + ((u - 0xD800) << 10) + (lo - 0xDC00);
          i += 2;
        }
      }
      append_utf8(out, u);  // a lone surrogate becomes U+FFFD
    }
    return out;
  }
  if (bytes.size() >= 3 && bytes.substr(0, 3) == "\xEF\xBB\xBF") bytes.remove_prefix(3);
  return utf8_or_latin1(bytes);
}

namespace {

struct Word {
  std::string text;
  int column = 0;  // 1-based
};

std::vector<Word> split_words(std::string_view line) {
  std::vector<Word> words;
  size_t i = 0;
  while (i < line.size()) {
    if (line[i] == ' ' || line[i] == '\t' || line[i] == '\r') {
      ++i;
      continue;
    }
    size_t j = i;
    if (line[i] == '"') {  // a quoted string, kept with its quotes
      j = line.find('"', i + 1);
      j = j == std::string_view::npos ? line.size() : j + 1;
    } else {
      while (j < line.size() && line[j] != ' ' && line[j] != '\t' && line[j] != '\r') ++j;
    }
    words.push_back({std::string(line.substr(i, j - i)), int(i) + 1});
    i = j;
  }
  return words;
}

std::string format_number(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

// One keyword line.
struct Line {
  int number = 0;
  std::vector<Word> words;
  const std::string& keyword() const { return words[0].text; }
};

// What a surface block says, in file units.
struct ZemaxSurface {
  int number = 0;            // n of "SURF n"
  int line = 0;              // line of "SURF n"
  std::string type = "STANDARD";
  int type_line = 0;
  double curvature = 0;
  std::optional<double> thickness;  // DISZ; nullopt = INFINITY
  int thickness_line = 0;
  double semi_diameter = 0;  // DIAM's first number (0: not given)
  int diam_line = 0;
  std::optional<double> clap_max;  // CLAP max radius
  int clap_line = 0;
  double conic = 0;
  std::array<double, 8> parm{};  // PARM 1..8: coefficients of r^2 .. r^16
  bool stop = false;
  // GLAS: name, and the model flag with its values.
  bool has_glass = false;
  std::string glass_name;
  int glass_line = 0;
  int glass_mode = 0;  // 0 catalogue, 1 model (nd, vd given), 2 pickup from glass_pickup
  int glass_pickup = 0;
  double model_nd = 0, model_vd = 0;
};

// Where a lens row came from.
struct ZemaxRowSource {
  int surface = 0;  // SURF n
  int line = 0, diam_line = 0, thickness_line = 0, glass_line = 0;
};

class ZemaxParser {
 public:
  ZemaxParser(const std::string& path, const GlassLookup& lookup) : m_path(path), m_lookup_glass(lookup) {}
  LensPrescription parse(std::string_view text);

 private:
  [[noreturn]] void fail(int line, const std::string& message) const { throw InputError({m_path, line, 0}, message); }
  [[noreturn]] void fail_surface(int line, const ZemaxSurface& s, const std::string& message) const {
    fail(line, "SURF " + std::to_string(s.number) + ": " + message);
  }
  double number(const Line& l, size_t index) const;
  int whole_number(const Line& l, size_t index) const;
  void read_top_level(const Line& l);
  void read_surface_keyword(const Line& l, ZemaxSurface& s);
  void skip(const Line& l) { m_skipped.push_back("line " + std::to_string(l.number) + ": " + l.keyword()); }
  GlassIndex resolve_glass(const ZemaxSurface& s, const std::vector<GlassIndex>& earlier) const;
  LensPrescription build();
  void size_apertures(LensPrescription& lens, const std::vector<ZemaxRowSource>& sources,
                      std::optional<double> object_distance_mm) const;

  std::string m_path;
  const GlassLookup& m_lookup_glass;
  std::vector<ZemaxSurface> m_surfaces;
  std::vector<std::string> m_skipped;
  std::vector<std::string> m_warnings;
  std::vector<std::string> m_makers;  // GCAT
  std::string m_name;
  double m_unit_mm = 1;
  enum class ApertureType { None, EntrancePupil, FNumber, FloatingStop } m_aperture_type = ApertureType::None;
  double m_aperture_value = 0;
  std::string m_aperture_keyword;  // "ENPD 12.5", for messages
  int m_aperture_line = 0;
  int m_field_type = 0;    // FTYP: 0 angle (degrees), 1 object height, 2/3 image height (lens units)
  int m_field_count = -1;  // FTYP's number of fields in use (-1: all listed)
  std::vector<double> m_fields;  // |XFLN|, |YFLN| values
};

double ZemaxParser::number(const Line& l, size_t index) const {
  if (index >= l.words.size())
    fail(l.number, l.keyword() + ": expected a number after it as value " + std::to_string(index));
  const std::string& w = l.words[index].text;
  double value = 0;
  std::string_view digits = w;
  if (digits.size() > 1 && digits[0] == '+') digits.remove_prefix(1);
  const auto [ptr, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
  if (ec != std::errc() || ptr != digits.data() + digits.size() || !std::isfinite(value))
    fail(l.number, l.keyword() + ": expected a finite number, found '" + w + "'");
  return value;
}

// A count, a type code or a surface number: a whole number that an int holds (a cast of
// 280813217163 to int would be undefined behaviour).
int ZemaxParser::whole_number(const Line& l, size_t index) const {
  const double value = number(l, index);
  if (value != std::trunc(value) || std::abs(value) > 1e9)
    fail(l.number, l.keyword() + ": expected a whole number of at most 10^9 as value " + std::to_string(index) +
                       ", found " + quote_input(l.words[index].text));
  return int(value);
}

// Keywords that change what the optics would be and that the renderer cannot represent.
const std::map<std::string, std::string, std::less<>>& unsupported_top_level() {
  static const std::map<std::string, std::string, std::less<>> m = {
      {"OBNA", "an object-space numerical aperture as the aperture definition"},
      {"OBSC", "an obscuration"},
      {"NSCS", "non-sequential components"},
      {"NSOB", "non-sequential objects"},
  };
  return m;
}
const std::map<std::string, std::string, std::less<>>& unsupported_surface() {
  static const std::map<std::string, std::string, std::less<>> m = {
      {"OBSC", "an obscuration"},           {"OBDC", "a decentred obscuration"},
      {"SQAP", "a rectangular aperture"},   {"SQOB", "a rectangular obscuration"},
      {"ELAP", "an elliptical aperture"},   {"ELOB", "an elliptical obscuration"},
      {"SPID", "a spider"},                 {"UDAP", "a user-defined aperture"},
      {"UDOB", "a user-defined obscuration"}, {"DECX", "a decentre"},
      {"DECY", "a decentre"},               {"TILX", "a tilt"},
      {"TILY", "a tilt"},                   {"TILZ", "a tilt"},
      {"SCBD", "a tilt/decentre"},          {"XDAT", "extra data (a surface type beyond even aspheres)"},
      {"GRID", "grid sag data"},
      // Not a keyword OpticStudio documents for sequential surfaces; a thickness other than
      // DISZ's could move every later surface, so it is refused rather than guessed.
      {"THIC", "a thickness keyword other than DISZ"},
  };
  return m;
}

void ZemaxParser::read_top_level(const Line& l) {
  const std::string& k = l.keyword();
  if (k == "UNIT") {
    if (l.words.size() < 2) fail(l.number, "UNIT: expected MM, CM, IN or M");
    const std::string& u = l.words[1].text;
    if (u == "MM") m_unit_mm = 1;
    else if (u == "CM") m_unit_mm = 10;
    else if (u == "IN") m_unit_mm = 25.4;
    else if (u == "M" || u == "METER") m_unit_mm = 1000;
    else fail(l.number, "UNIT " + u + " is not supported (MM, CM, IN or M)");
  } else if (k == "MODE") {
    if (l.words.size() < 2 || l.words[1].text != "SEQ")
      fail(l.number, "MODE " + (l.words.size() < 2 ? std::string() : l.words[1].text) +
                         " is not supported: only sequential (MODE SEQ) files");
  } else if (k == "NAME") {
    for (size_t i = 1; i < l.words.size(); ++i) m_name += (i > 1 ? " " : "") + l.words[i].text;
  } else if (k == "GCAT") {
    for (size_t i = 1; i < l.words.size(); ++i) m_makers.push_back(l.words[i].text);
  } else if (k == "ENPD" || k == "FNUM") {
    m_aperture_type = k == "ENPD" ? ApertureType::EntrancePupil : ApertureType::FNumber;
    m_aperture_value = number(l, 1), m_aperture_line = l.number;
    m_aperture_keyword = k + " " + l.words[1].text;
    if (!(m_aperture_value > 0))
      fail(l.number, m_aperture_keyword + ": the " + (k == "ENPD" ? "entrance pupil diameter" : "f-number") +
                         " must be positive");
  } else if (k == "FLOA") {
    m_aperture_type = ApertureType::FloatingStop, m_aperture_line = l.number;
  } else if (k == "MNUM") {
    if (l.words.size() >= 2 && number(l, 1) > 1)
      fail(l.number, "MNUM " + l.words[1].text + ": multi-configuration files (zooms) are not supported");
    skip(l);
  } else if (k == "FTYP") {
    // FTYP type telecentric fields wavelengths ... afocal (optiland's reading).
    if (l.words.size() >= 3 && number(l, 2) != 0) fail(l.number, "FTYP: telecentric object space is not supported");
    if (l.words.size() >= 8 && number(l, 7) != 0) fail(l.number, "FTYP: afocal image space is not supported");
    m_field_type = l.words.size() >= 2 ? whole_number(l, 1) : 0;
    if (l.words.size() >= 4) m_field_count = whole_number(l, 3);
  } else if (k == "XFLN" || k == "YFLN") {
    // Field values; with FTYP's count, only the first ones are in use.
    const size_t used = m_field_count < 0 ? l.words.size() - 1 : std::min(l.words.size() - 1, size_t(m_field_count));
    for (size_t i = 1; i <= used; ++i) m_fields.push_back(std::abs(number(l, i)));
  } else if (const auto it = unsupported_top_level().find(k); it != unsupported_top_level().end()) {
    fail(l.number, k + " (" + it->second + ") is not supported");
  } else {
    skip(l);
  }
}

void ZemaxParser::read_surface_keyword(const Line& l, ZemaxSurface& s) {
  const std::string& k = l.keyword();
  if (k == "TYPE") {
    if (l.words.size() < 2) fail_surface(l.number, s, "TYPE: expected a surface type");
    s.type = l.words[1].text;
    s.type_line = l.number;
    if (s.type != "STANDARD" && s.type != "EVENASPH")
      fail_surface(l.number, s, "TYPE " + s.type + " is not supported (STANDARD and EVENASPH are)");
  } else if (k == "CURV") {
    s.curvature = number(l, 1);
  } else if (k == "DISZ") {
    s.thickness_line = l.number;
    if (l.words.size() >= 2 && l.words[1].text == "INFINITY") s.thickness.reset();
    else s.thickness = number(l, 1);
  } else if (k == "DIAM") {
    s.semi_diameter = number(l, 1), s.diam_line = l.number;
  } else if (k == "CLAP") {
    if (number(l, 1) != 0) fail_surface(l.number, s, "CLAP with an inner radius (an annular aperture) is not supported");
    s.clap_max = number(l, 2), s.clap_line = l.number;
  } else if (k == "CONI") {
    s.conic = number(l, 1);
  } else if (k == "PARM") {
    const double index = number(l, 1);
    if (index != std::floor(index) || index < 1 || index > 8)
      fail_surface(l.number, s, "PARM " + l.words[1].text + ": expected an index 1..8");
    s.parm[size_t(index) - 1] = number(l, 2);
  } else if (k == "STOP") {
    s.stop = true;
  } else if (k == "GLAS") {
    if (l.words.size() < 2) fail_surface(l.number, s, "GLAS: expected a glass name");
    s.has_glass = true;
    s.glass_line = l.number;
    s.glass_name = l.words[1].text;
    if (s.glass_name == "MIRROR") fail_surface(l.number, s, "GLAS MIRROR (a mirror) is not supported");
    s.glass_mode = l.words.size() >= 3 ? whole_number(l, 2) : 0;
    if (s.glass_mode == 1) {
      s.model_nd = number(l, 4);
      s.model_vd = l.words.size() >= 6 ? number(l, 5) : 0;
    } else if (s.glass_mode == 2) {
      s.glass_pickup = whole_number(l, 3);
    } else if (s.glass_mode != 0) {
      fail_surface(l.number, s, "GLAS " + s.glass_name + ": glass solve type " + l.words[2].text + " is not supported");
    }
  } else if (const auto it = unsupported_surface().find(k); it != unsupported_surface().end()) {
    fail_surface(l.number, s, k + " (" + it->second + ") is not supported");
  } else {
    skip(l);
  }
}

// Keywords of a SURF block (Zemax indents them, but not every writer does): those
// read_surface_keyword reads or refuses, and those that do not change the optics (comments,
// display, coatings, mechanical data, solves and variables of the optimiser).
bool is_surface_keyword(std::string_view k) {
  static const std::set<std::string, std::less<>> keys = {
      "TYPE", "CURV", "DISZ", "DIAM", "CLAP", "CONI", "PARM", "STOP", "GLAS", "COMM", "HIDE", "MIRR", "SLAB", "POPS",
      "COAT", "FLAP", "FIMP", "MEMA", "OEMA", "MAZH", "SSID", "PZUP", "LOCK", "OBSC", "OBDC", "SQAP", "SQOB",
      "ELAP", "ELOB", "SPID", "UDAP", "UDOB", "DECX", "DECY", "TILX", "TILY", "TILZ", "SCBD", "XDAT", "GRID", "TCE",
      "VPAR", "VCON", "VDSZ", "VCRV", "PPAR", "IGNR", "THIC"};
  return keys.contains(k);
}

// Keywords of the file as a whole, which OpticStudio writes before the first SURF (system
// data) or after the last (tolerances, configurations, non-sequential data); read_top_level
// reads, refuses or skips them wherever they are. GLRS (glass substitution rules) and GSTD
// (glass stock defaults) steer the optimiser's glass choice, not the lens.
bool is_top_level_keyword(std::string_view k) {
  static const std::set<std::string, std::less<>> keys = {
      "VERS", "MODE", "NAME", "NOTE", "PFIL", "LANG", "UNIT", "ENPD", "ENVD", "GFAC", "GCAT", "XFLN", "YFLN",
      "FWGN", "VDXN", "VDYN", "VCXN", "VCYN", "VANN", "ZVDX", "ZVDY", "ZVCX", "ZVCY",
      "ZVAN", "WAVL", "WAVM", "WAVN", "WWGT", "WWGN", "PWAV", "RAIM", "PUSH", "SDMA", "FTYP", "ROPD", "PICB",
      "POLS", "GLRS", "GSTD", "NSCD", "COFN", "FNUM", "FLOA", "OBNA", "NSCS", "NSOB", "MNUM", "MOFF", "TOL",
      "CONF", "BLNK"};
  return keys.contains(k);
}

LensPrescription ZemaxParser::parse(std::string_view text) {
  int line_number = 0;
  size_t pos = 0;
  ZemaxSurface* current = nullptr;
  while (pos <= text.size()) {
    size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view raw = text.substr(pos, end - pos);
    ++line_number;
    Line l{line_number, split_words(raw)};
    if (!l.words.empty()) {
      const std::string& k = l.keyword();
      if (k == "SURF") {
        // The limit counts SURF blocks, the object and image surfaces included.
        check_surface_count(m_surfaces.size() + 1, {m_path, l.number, l.words[0].column});
        const double n = number(l, 1);
        if (n != double(m_surfaces.size()))
          fail(l.number, "SURF " + l.words[1].text + ": expected SURF " + std::to_string(m_surfaces.size()) +
                             " (surfaces are numbered in order from 0)");
        m_surfaces.push_back({});
        current = &m_surfaces.back();
        current->number = int(n);
        current->line = l.number;
      } else if (current != nullptr && is_surface_keyword(k)) {
        read_surface_keyword(l, *current);
      } else if (current == nullptr || is_top_level_keyword(k)) {
        read_top_level(l);
      } else {
        // An unknown keyword inside a SURF block: it stays in that surface, so the keywords
        // after it are still the surface's (issue 27: it ended the block, and a GLAS after it
        // was skipped as a top-level line). What it says is not known: a warning, so that a
        // lens that may differ from OpticStudio's does not load without a word.
        m_warnings.push_back(FileLoc{m_path, l.number, l.words[0].column}.to_string() + ": SURF " +
                             std::to_string(current->number) + ": unknown keyword " + quote_input(k) +
                             " ignored (lenses/FORMAT.md lists the keywords read)");
      }
    }
    if (end == text.size()) break;
    pos = end + 1;
  }
  return build();
}

// `earlier` holds the media of the surfaces before s, resolved in file order, so that a
// chain of pickups costs one step per surface (a recursion per pickup was O(N^2) with N
// frames on the stack, issue 25).
GlassIndex ZemaxParser::resolve_glass(const ZemaxSurface& s, const std::vector<GlassIndex>& earlier) const {
  if (!s.has_glass) return {};
  const FileLoc where{m_path, s.glass_line, 0};
  switch (s.glass_mode) {
    case 1:
      if (!(s.model_nd >= 1)) fail_surface(s.glass_line, s, "GLAS: model glass index " + format_number(s.model_nd) + " < 1");
      if (s.model_vd > 0) return {s.model_nd, s.model_vd, std::nullopt};
      return {s.model_nd, std::nullopt, std::nullopt};
    case 2:
      if (s.glass_pickup < 0 || s.glass_pickup >= s.number)
        fail_surface(s.glass_line, s, "GLAS pickup from surface " + std::to_string(s.glass_pickup) +
                                          ", which is not an earlier surface");
      LR_CHECK(size_t(s.glass_pickup) < earlier.size());
      return earlier[size_t(s.glass_pickup)];
    default:
      return m_lookup_glass(s.glass_name, m_makers, where);
  }
}

// A paraxial ray through the rows (y-nu trace, Smith, Modern Optical Engineering §3): its
// height at each surface's vertex plane, starting at height y with slope u in object space
// (air); the surfaces' paraxial curvature is c + 2 A_2.
struct ParaxialRay {
  std::vector<double> y;
  double u_out = 0;  // slope after the last surface
};
ParaxialRay trace_paraxial(const std::vector<LensSurfaceSpec>& rows, double y, double u) {
  ParaxialRay ray;
  double n = 1;
  for (size_t i = 0; i < rows.size(); ++i) {
    const LensSurfaceSpec& s = rows[i];
    ray.y.push_back(y);
    const double n2 = s.ior == 0 ? 1.0 : s.ior;
    const double c = (s.radius_mm == 0 ? 0.0 : 1.0 / s.radius_mm) + 2 * s.asphere_coefficients[0];
    u = (n * u - y * (n2 - n) * c) / n2;
    if (i + 1 < rows.size()) y += s.thickness_mm * u;
    n = n2;
  }
  ray.u_out = u;
  return ray;
}

LensPrescription ZemaxParser::build() {
  if (m_surfaces.size() < 3)
    fail(0, "expected an object surface, at least one lens surface and an image surface, found " +
                std::to_string(m_surfaces.size()) + " SURF blocks");
  const ZemaxSurface& object = m_surfaces.front();
  const ZemaxSurface& image = m_surfaces.back();
  if (object.stop) fail_surface(object.line, object, "the object surface cannot be the stop");
  if (image.stop) fail_surface(image.line, image, "the image surface cannot be the stop");
  std::vector<GlassIndex> media;  // behind each surface, in file order
  for (const ZemaxSurface& s : m_surfaces) media.push_back(resolve_glass(s, media));
  if (object.has_glass && media.front().nd != 1) fail_surface(object.glass_line, object, "object space must be air");

  LensPrescription lens;
  lens.path = m_path;
  lens.format = LensFileFormat::Zemax;
  lens.skipped = m_skipped;
  lens.warnings = m_warnings;
  if (!m_name.empty()) lens.comments.push_back(" NAME " + m_name);
  const double u = m_unit_mm;
  std::vector<ZemaxRowSource> sources;
  double n_before = 1;
  for (size_t i = 1; i + 1 < m_surfaces.size(); ++i) {
    const ZemaxSurface& s = m_surfaces[i];
    if (!s.thickness && s.thickness_line == 0) fail_surface(s.line, s, "no DISZ (the distance to the next surface)");
    if (!s.thickness) fail_surface(s.thickness_line, s, "DISZ INFINITY is only allowed on the object surface");
    LensSurfaceSpec row;
    row.source_line = s.line;
    row.radius_mm = s.curvature == 0 ? 0.0 : u / s.curvature;
    row.thickness_mm = *s.thickness * u;
    const GlassIndex& g = media[i];
    row.ior = g.nd;
    row.abbe_number = g.vd;
    row.glass = g.glass;
    if (s.has_glass && s.glass_mode == 0) row.glass_name = s.glass_name;
    row.conic = s.conic;
    if (s.type == "EVENASPH") {
      // PARM k multiplies r^(2k): in millimetres its value scales by unit^(1 - 2k).
      for (int k = 1; k <= 8; ++k) row.asphere_coefficients[size_t(k) - 1] = s.parm[size_t(k) - 1] * std::pow(u, 1 - 2 * k);
    }
    row.aperture_diameter_mm = 2 * u * (s.clap_max ? *s.clap_max : s.semi_diameter);
    row.is_stop = s.stop;
    const bool dummy = row.radius_mm == 0 && row.ior == n_before && !row.is_stop && row.aperture_diameter_mm == 0;
    n_before = row.ior;
    if (dummy) {
      // A flat surface between equal media with no aperture does nothing: its distance
      // goes to the previous surface (or, before the first lens surface, is dropped).
      if (!lens.surfaces.empty()) lens.surfaces.back().thickness_mm += row.thickness_mm;
      continue;
    }
    sources.push_back({.surface = s.number, .line = s.line, .diam_line = s.clap_max ? s.clap_line : s.diam_line,
                       .thickness_line = s.thickness_line, .glass_line = s.glass_line});
    lens.surfaces.push_back(row);
  }
  if (lens.surfaces.empty()) fail(0, "no lens surfaces between the object and the image surface");
  for (size_t i = 0; i < lens.surfaces.size(); ++i)
    if (lens.surfaces[i].is_stop) {
      if (lens.stop_index >= 0)
        fail(sources[i].line, "SURF " + std::to_string(sources[i].surface) + ": a second STOP (the first is SURF " +
                                  std::to_string(sources[size_t(lens.stop_index)].surface) + ")");
      lens.stop_index = int(i);
    }
  if (lens.stop_index < 0) fail(0, "no STOP surface");

  size_apertures(lens, sources, object.thickness ? std::optional<double>(*object.thickness * u) : std::nullopt);
  std::vector<SurfaceSource> checks;
  for (const ZemaxRowSource& src : sources) {
    const FileLoc at{m_path, src.line, 0};
    checks.push_back({at, {m_path, src.thickness_line, 0}, {m_path, src.glass_line ? src.glass_line : src.line, 0},
                      {m_path, src.diam_line ? src.diam_line : src.line, 0}, {m_path, src.glass_line, 0}});
  }
  check_lens_rows(lens, checks, StopRule::Flagged);
  return lens;
}


// The stop's semi-diameter from the aperture definition, and clear apertures for surfaces
// without DIAM, from two paraxial rays: A (height 1, parallel to the axis) and B (height 0,
// slope 1) at the first surface. Any paraxial ray is a A + b B; the chief ray crosses the
// stop's centre, so the entrance pupil (where it crosses the axis in object space) lies
// z_E = y_B(stop) / y_A(stop) behind the first vertex.
//  - ENPD D: the marginal ray through the pupil's rim, from the axial object point (parallel
//    for an object at infinity); its height at the stop is the stop's semi-diameter.
//  - FNUM N: Zemax's image-space F/# = EFL / entrance-pupil diameter, so D = EFL / N.
//  - FLOA (and no aperture keyword): the stop's DIAM; without one, the largest stop that no
//    other surface's DIAM vignettes on axis.
// A surface without DIAM gets |marginal| + |chief| height at the widest field (Zemax's
// automatic semi-diameters are the same envelope, with real rays).
void ZemaxParser::size_apertures(LensPrescription& lens, const std::vector<ZemaxRowSource>& sources,
                                 std::optional<double> object_distance_mm) const {
  auto& rows = lens.surfaces;
  const size_t stop = size_t(lens.stop_index);
  const ParaxialRay a = trace_paraxial(rows, 1, 0), b = trace_paraxial(rows, 0, 1);
  const auto fail_at = [&](size_t row, const std::string& message) {
    fail(sources[row].line, "SURF " + std::to_string(sources[row].surface) + ": " + message);
  };
  if (a.y[stop] == 0) fail_at(stop, "a ray parallel to the axis crosses the stop at its centre; cannot size the stop");
  const double z_pupil = b.y[stop] / a.y[stop];
  // Marginal ray with height 1 at the entrance pupil: coefficients (alpha, beta) of A and B.
  double alpha = 1, beta = 0;
  if (object_distance_mm) {
    if (*object_distance_mm + z_pupil <= 0) fail(0, "the object surface lies behind the entrance pupil");
    beta = 1 / (*object_distance_mm + z_pupil);
    alpha = beta * *object_distance_mm;
  }
  auto marginal_height = [&](size_t i) { return alpha * a.y[i] + beta * b.y[i]; };
  const double stop_per_pupil = std::abs(marginal_height(stop));
  const double efl = a.u_out == 0 ? 0.0 : -1.0 / a.u_out;
  double stop_semi = 0;
  switch (m_aperture_type) {
    case ApertureType::EntrancePupil: stop_semi = 0.5 * m_aperture_value * m_unit_mm * stop_per_pupil; break;
    case ApertureType::FNumber:
      if (!(efl > 0)) fail(m_aperture_line, "FNUM needs a lens with a positive focal length, found " + format_number(efl));
      stop_semi = 0.5 * efl / m_aperture_value * stop_per_pupil;
      break;
    case ApertureType::FloatingStop:
    case ApertureType::None: {
      stop_semi = 0.5 * rows[stop].aperture_diameter_mm;
      if (stop_semi > 0) break;
      double pupil = INFINITY;
      for (size_t i = 0; i < rows.size(); ++i)
        if (i != stop && rows[i].aperture_diameter_mm > 0 && marginal_height(i) != 0)
          pupil = std::min(pupil, 0.5 * rows[i].aperture_diameter_mm / std::abs(marginal_height(i)));
      if (!std::isfinite(pupil))
        fail_at(stop, "the stop has no DIAM and no ENPD or FNUM sizes it (nor DIAM on the other surfaces)");
      stop_semi = pupil * stop_per_pupil;
      break;
    }
  }
  // ENPD 1e300 overflowed to a stop of infinite size, then read as "aperture 0" (issue 27).
  if (m_aperture_type == ApertureType::EntrancePupil || m_aperture_type == ApertureType::FNumber) {
    if (!(2 * stop_semi >= kMinApertureMm && 2 * stop_semi <= kMaxLengthMm))
      fail(m_aperture_line, m_aperture_keyword + ": gives the stop (SURF " + std::to_string(sources[stop].surface) +
                                ") a diameter of " + format_number(2 * stop_semi) + " mm, out of range (" +
                                format_number(kMinApertureMm) + " to " + format_number(kMaxLengthMm) + " mm)");
  }
  rows[stop].aperture_diameter_mm = 2 * stop_semi;
  // Clear apertures from the marginal and chief rays at the widest field.
  const double pupil_semi = stop_semi / stop_per_pupil;
  double field_tan = 0;
  const double widest = m_fields.empty() ? 0.0 : *std::max_element(m_fields.begin(), m_fields.end());
  if (m_field_type == 0) field_tan = std::tan(widest * std::numbers::pi / 180);
  else if (m_field_type == 1 && object_distance_mm) field_tan = widest * m_unit_mm / (*object_distance_mm + z_pupil);
  else if (efl > 0) field_tan = widest * m_unit_mm / efl;
  const double chief_alpha = -field_tan * b.y[stop] / a.y[stop];
  std::vector<bool> computed(rows.size(), false);
  for (size_t i = 0; i < rows.size(); ++i) {
    if (rows[i].aperture_diameter_mm > 0) continue;
    computed[i] = true;
    const double semi = pupil_semi * std::abs(marginal_height(i)) + std::abs(chief_alpha * a.y[i] + field_tan * b.y[i]);
    if (!(semi > 0)) fail_at(i, "no DIAM, and the paraxial rays give it no height");
    rows[i].aperture_diameter_mm = 2 * std::min(semi, surface_shape_of(rows[i]).max_height_mm());
  }
  // An element cannot be wider than where its two faces meet: computed apertures end there.
  for (size_t i = 0; i + 1 < rows.size(); ++i) {
    if (!computed[i] && !computed[i + 1]) continue;
    const double h_max = 0.5 * std::max(rows[i].aperture_diameter_mm, rows[i + 1].aperture_diameter_mm);
    if (const std::optional<double> h0 = caps_crossing_height_mm(rows[i], rows[i + 1], h_max)) {
      for (const size_t k : {i, i + 1})
        if (computed[k]) rows[k].aperture_diameter_mm = std::min(rows[k].aperture_diameter_mm, 2 * *h0);
    }
  }
  for (size_t i = 0; i < rows.size(); ++i)
    if (computed[i])
      lens.comments.push_back(" lensrender: SURF " + std::to_string(sources[i].surface) +
                              " has no DIAM; its clear semi-aperture is the paraxial ray envelope (or where the "
                              "element's faces meet), " + format_number(0.5 * rows[i].aperture_diameter_mm) + " mm");
}

}  // namespace

LensPrescription parse_zemax_text(std::string_view text, const std::string& path, const GlassLookup& lookup_glass) {
  return ZemaxParser(path, lookup_glass).parse(text);
}

}  // namespace lr
