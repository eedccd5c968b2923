// Reader for lens prescriptions in the three text formats of lenses/FORMAT.md.
//
// The reader works on lines and tokens (not on a flat list of numbers as pbrt does), so
// that every complaint can name the line and column, CRLF and missing final newlines are
// harmless, and a row with the wrong number of columns is caught instead of shifting
// every later number into the wrong column.
#include "lens_files/table_file.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "core/error.h"
#include "lens_files/lens_checks.h"
#include "lens_files/lens_text.h"

namespace lr {
namespace {

struct Token {
  double value = 0;
  int column = 0;  // 1-based
};

struct Row {
  int line = 0;
  std::vector<Token> tokens;
};

std::string format_number(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

// Splits the text into numeric rows and comments. Throws on any token that is not a
// finite number.
void tokenize(std::string_view text, const std::string& path, std::vector<Row>* rows,
              std::vector<std::string>* comments) {
  // A UTF-8 byte order mark, as Windows editors save it, is not part of the first line.
  if (text.starts_with("\xEF\xBB\xBF")) text.remove_prefix(3);
  int line_number = 0;
  size_t pos = 0;
  while (pos <= text.size()) {
    size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(pos, end - pos);
    ++line_number;
    const size_t hash = line.find('#');
    if (hash != std::string_view::npos) {
      std::string_view comment = line.substr(hash + 1);
      while (!comment.empty() && is_blank(comment.back())) comment.remove_suffix(1);
      // A comment is kept for `lens info` and `lens convert` (JSON, which must be UTF-8).
      comments->push_back(utf8_or_latin1(comment));
      line = line.substr(0, hash);
    }
    Row row{line_number, {}};
    size_t i = 0;
    while (i < line.size()) {
      if (is_blank(line[i])) {
        ++i;
        continue;
      }
      size_t j = i;
      while (j < line.size() && !is_blank(line[j])) ++j;
      const std::string_view word = line.substr(i, j - i);
      const int column = int(i) + 1;
      double value = 0;
      // A leading '+' is valid in C's strtod but not in from_chars.
      std::string_view digits = word;
      if (digits.size() > 1 && digits[0] == '+') digits.remove_prefix(1);
      const auto [ptr, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
      if (ec != std::errc() || ptr != digits.data() + digits.size())
        throw InputError({path, line_number, column}, "expected a number, found " + quote_input(word));
      if (!std::isfinite(value))
        throw InputError({path, line_number, column}, "expected a finite number, found " + quote_input(word));
      row.tokens.push_back({value, column});
      i = j;
    }
    if (!row.tokens.empty()) rows->push_back(std::move(row));
    if (end == text.size()) break;
    pos = end + 1;
  }
}

// Surface that limits an axial beam from infinity, by a paraxial marginal ray (y-nu trace,
// Smith, Modern Optical Engineering §3): the one with the smallest aperture radius / |y|.
int find_axial_beam_limit(const std::vector<LensSurfaceSpec>& surfaces) {
  double y = 1, nu = 0, n = 1;
  double best_ratio = INFINITY;
  int best = -1;
  for (size_t i = 0; i < surfaces.size(); ++i) {
    const LensSurfaceSpec& s = surfaces[i];
    const double n_behind = s.ior == 0 ? 1.0 : s.ior;
    if (std::abs(y) > 0) {
      const double ratio = 0.5 * s.aperture_diameter_mm / std::abs(y);
      if (ratio < best_ratio) {
        best_ratio = ratio;
        best = int(i);
      }
    }
    const double power = s.radius_mm == 0 ? 0 : (n_behind - n) / s.radius_mm;
    nu -= y * power;
    n = n_behind;
    y += s.thickness_mm * nu / n;
  }
  return best;
}

}  // namespace

LensPrescription parse_lens_text(std::string_view text, const std::string& path, LensFileFormat format) {
  LensPrescription lens;
  lens.path = path;
  {
    std::string name = std::filesystem::path(path).filename().string();
    if (name.size() > 4 && name.ends_with(".dat")) name.resize(name.size() - 4);
    lens.name = name;
  }
  std::vector<Row> rows;
  tokenize(text, path, &rows, &lens.comments);
  if (rows.empty()) throw InputError({path, 0, 0}, "no lens surfaces (the file is empty or holds only comments)");

  // ISET: one number (the nominal focal length) before the table.
  size_t first_row = 0;
  if (format == LensFileFormat::Auto && rows[0].tokens.size() == 1) format = LensFileFormat::Iset;
  if (format == LensFileFormat::Iset) {
    const Row& r = rows[0];
    if (r.tokens.size() != 1)
      throw InputError({path, r.line, r.tokens[0].column},
                       "ISET format: expected the focal length (one number) before the table, found " +
                           std::to_string(r.tokens.size()) + " numbers");
    if (r.tokens[0].value <= 0)
      throw InputError({path, r.line, r.tokens[0].column},
                       "ISET format: the focal length must be positive, found " + format_number(r.tokens[0].value));
    lens.nominal_focal_length_mm = r.tokens[0].value;
    first_row = 1;
  }
  if (first_row >= rows.size()) throw InputError({path, 0, 0}, "no lens surfaces after the focal length");
  if (rows.size() - first_row > kMaxLensSurfaces) {
    const Row& extra = rows[first_row + kMaxLensSurfaces];
    check_surface_count(rows.size() - first_row, {path, extra.line, extra.tokens[0].column});
  }

  for (size_t i = first_row; i < rows.size(); ++i) {
    const Row& r = rows[i];
    if (r.tokens.size() > 5)
      throw InputError({path, r.line, r.tokens[5].column},
                       "expected 4 numbers per row (radius, thickness, index, aperture diameter) and an optional "
                       "Abbe number, found " + std::to_string(r.tokens.size()));
    if (r.tokens.size() < 4)
      throw InputError({path, r.line, r.tokens[0].column},
                       "expected 4 numbers per row (radius, thickness, index, aperture diameter) and an optional "
                       "Abbe number, found " + std::to_string(r.tokens.size()));
  }
  const size_t n = rows.size() - first_row;
  auto row_at = [&](size_t k) -> const Row& { return rows[first_row + k]; };
  auto loc = [&](size_t k, int col) { return FileLoc{path, row_at(k).line, row_at(k).tokens[col].column}; };

  // pbrt ends with thickness 0 (the film distance is not in the table); axpos starts with
  // position 0 (there is no previous surface). A table whose first thickness is not 0 cannot
  // be axpos: it is pbrt, and a last thickness other than 0 is the image distance (the patent
  // lenses in lenses/patents/).
  if (format == LensFileFormat::Auto) {
    const bool first_zero = row_at(0).tokens[1].value == 0;
    const bool last_zero = row_at(n - 1).tokens[1].value == 0;
    if (n == 1 || !first_zero) {
      format = LensFileFormat::Pbrt;
    } else if (!last_zero) {
      format = LensFileFormat::Axpos;
    } else {
      throw InputError(loc(0, 1),
                       "cannot tell the format: the first and the last row both have thickness 0 (pbrt files end "
                       "with 0, Kolb axpos files start with 0); name it with --lens-format");
    }
  }
  lens.format = format;
  if (format == LensFileFormat::Axpos && row_at(0).tokens[1].value != 0)
    throw InputError(loc(0, 1), "axpos format: the first row's position must be 0 (there is no previous surface), found " +
                                    format_number(row_at(0).tokens[1].value));

  std::vector<SurfaceSource> sources(n);
  for (size_t k = 0; k < n; ++k) {
    const Row& r = row_at(k);
    LensSurfaceSpec s;
    s.radius_mm = r.tokens[0].value;
    s.ior = r.tokens[2].value;
    s.aperture_diameter_mm = r.tokens[3].value;
    if (r.tokens.size() == 5) s.abbe_number = r.tokens[4].value;
    s.source_line = r.line;
    SurfaceSource& src = sources[k];
    src.radius = loc(k, 0);
    src.ior = loc(k, 2);
    src.aperture = loc(k, 3);
    if (s.abbe_number) src.abbe = loc(k, 4);
    if (format == LensFileFormat::Axpos) {
      // thickness[i] = axpos[i + 1]; the last surface has nothing behind it in the table.
      s.thickness_mm = k + 1 < n ? row_at(k + 1).tokens[1].value : 0.0;
      src.thickness = k + 1 < n ? loc(k + 1, 1) : loc(k, 1);
    } else {
      s.thickness_mm = r.tokens[1].value;
      src.thickness = loc(k, 1);
    }
    lens.surfaces.push_back(s);
  }

  // ISET writes the image distance into the last glass thickness and, in some files, ends
  // with a flat "image plane" row. Such a row is dropped when it is the only flat row and
  // is at least as wide as every glass surface (it could not act as a stop); FORMAT.md.
  bool dropped_image_marker = false;
  if (format == LensFileFormat::Iset && lens.surfaces.size() >= 2 && lens.surfaces.back().radius_mm == 0) {
    const bool only_flat_row =
        std::count_if(lens.surfaces.begin(), lens.surfaces.end(), [](const LensSurfaceSpec& s) { return s.radius_mm == 0; }) == 1;
    double widest_glass = 0;
    for (size_t k = 0; k + 1 < lens.surfaces.size(); ++k)
      widest_glass = std::max(widest_glass, lens.surfaces[k].aperture_diameter_mm);
    if (only_flat_row && lens.surfaces.back().aperture_diameter_mm >= widest_glass) {
      lens.surfaces.pop_back();
      sources.pop_back();
      dropped_image_marker = true;
    }
  }

  check_lens_rows(lens, sources, StopRule::FlatRow);

  if (lens.stop_index < 0) {
    if (!dropped_image_marker) throw InputError({path, 0, 0}, "no aperture stop (a row with radius 0)");
    // The table (ISET with an image-plane marker) names no stop: the surface whose rim
    // limits the axial beam is the aperture stop, with an iris in contact with it.
    lens.stop_index = find_axial_beam_limit(lens.surfaces);
    LR_CHECK(lens.stop_index >= 0);
    lens.surfaces[lens.stop_index].is_stop = true;
  }
  return lens;
}

}  // namespace lr
