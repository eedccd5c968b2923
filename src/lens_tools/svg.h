// Minimal SVG 1.1 writer for the lens drawings and charts: well-formed XML by
// construction (every text and attribute value is escaped), numbers in a fixed short form.
#pragma once
#include <span>
#include <sstream>
#include <string>
#include <string_view>

#include "core/vec.h"

namespace lr {

// XML text and attribute values: &, <, >, " and ' escaped, and every byte that is not
// printable UTF-8 shown as \xNN (printable_inline), so the file is valid XML for any input.
std::string escape_xml(std::string_view text);
// A relative file name as a URI reference (an href): bytes other than unreserved ones and
// '/' percent-encoded.
std::string escape_uri_path(std::string_view path);
// Shortest of fixed notation with `decimals` digits after the point, trailing zeros cut.
std::string format_number(double value, int decimals = 3);

class SvgWriter {
 public:
  // Canvas of width x height user units (px); y grows downward, as SVG has it.
  SvgWriter(double width, double height, std::string_view title);

  // `attributes` is written verbatim inside the tag: callers pass only literal names and
  // values built from numbers or escape_xml().
  void line(Vec2d a, Vec2d b, std::string_view attributes);
  void polyline(std::span<const Vec2d> points, std::string_view attributes);
  void polygon(std::span<const Vec2d> points, std::string_view attributes);
  void path(std::string_view d, std::string_view attributes);
  void circle(Vec2d centre, double radius, std::string_view attributes);
  void rect(Vec2d corner, Vec2d size, std::string_view attributes);
  // An image file drawn into the rectangle (href and SVG 1.1's xlink:href): file_name
  // relative to the SVG, percent-encoded here.
  void image(Vec2d corner, Vec2d size, std::string_view file_name, std::string_view attributes);
  // A small "x" marker (two lines in one path).
  void cross(Vec2d centre, double half_size, std::string_view attributes);
  void text(Vec2d at, std::string_view text, std::string_view attributes);
  void begin_group(std::string_view attributes);
  void end_group();
  // Closes the document and returns it.
  std::string finish();

 private:
  std::ostringstream m_out;
  int m_open_groups = 0;
};

// "M x y L x y ..." of a polyline, for path elements.
std::string svg_path_data(std::span<const Vec2d> points, bool closed);

}  // namespace lr
