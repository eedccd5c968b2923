#include "lens_tools/svg.h"

#include <cmath>
#include <cstdio>

#include "core/error.h"

namespace lr {

std::string escape_xml(std::string_view text) {
  // Bytes that are not printable UTF-8 (control characters, which XML 1.0 forbids even as
  // character references, C1 controls, invalid UTF-8 in a file declared UTF-8) are shown as
  // \xNN, as on the terminal (issue 25); a newline too, since every text here is one line.
  const std::string printable = printable_inline(text);
  std::string out;
  out.reserve(printable.size());
  for (char c : printable) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      case '\t': out += "&#9;"; break;  // an attribute value would turn a raw tab into a space
      default:
        out += c;
    }
  }
  return out;
}

std::string escape_uri_path(std::string_view path) {
  // RFC 3986: unreserved characters and '/' stay; every other byte (a space, '#', '?', '%',
  // non-ASCII, control bytes) is %XX, so the name is one path and nothing else.
  static const char* hex = "0123456789ABCDEF";
  std::string out;
  for (const char ch : path) {
    const auto c = static_cast<unsigned char>(ch);
    if ((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' || c == '.' ||
        c == '_' || c == '~' || c == '/') {
      out += char(c);
    } else {
      out += '%';
      out += hex[c >> 4];
      out += hex[c & 15];
    }
  }
  return out;
}

std::string format_number(double value, int decimals) {
  if (!std::isfinite(value)) return "0";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", decimals, value);
  std::string s = buffer;
  if (s.find('.') != std::string::npos) {
    while (s.back() == '0') s.pop_back();
    if (s.back() == '.') s.pop_back();
  }
  if (s == "-0") s = "0";
  return s;
}

std::string svg_path_data(std::span<const Vec2d> points, bool closed) {
  std::string d;
  for (size_t i = 0; i < points.size(); ++i) {
    d += (i == 0 ? "M" : " L");
    d += format_number(points[i].x, 2) + " " + format_number(points[i].y, 2);
  }
  if (closed && !points.empty()) d += " Z";
  return d;
}

SvgWriter::SvgWriter(double width, double height, std::string_view title) {
  m_out << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
        << "<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" width=\"" << format_number(width, 0)
        << "\" height=\"" << format_number(height, 0) << "\" viewBox=\"0 0 " << format_number(width, 0) << ' '
        << format_number(height, 0) << "\" font-family=\"sans-serif\">\n"
        << "<title>" << escape_xml(title) << "</title>\n"
        << "<rect x=\"0\" y=\"0\" width=\"" << format_number(width, 0) << "\" height=\"" << format_number(height, 0)
        << "\" fill=\"white\"/>\n";
}

static std::string points_attribute(std::span<const Vec2d> points) {
  std::string s;
  for (size_t i = 0; i < points.size(); ++i) {
    if (i) s += ' ';
    s += format_number(points[i].x, 2) + "," + format_number(points[i].y, 2);
  }
  return s;
}

void SvgWriter::line(Vec2d a, Vec2d b, std::string_view attributes) {
  m_out << "<line x1=\"" << format_number(a.x, 2) << "\" y1=\"" << format_number(a.y, 2) << "\" x2=\""
        << format_number(b.x, 2) << "\" y2=\"" << format_number(b.y, 2) << "\" " << attributes << "/>\n";
}

void SvgWriter::polyline(std::span<const Vec2d> points, std::string_view attributes) {
  m_out << "<polyline points=\"" << points_attribute(points) << "\" fill=\"none\" " << attributes << "/>\n";
}

void SvgWriter::polygon(std::span<const Vec2d> points, std::string_view attributes) {
  m_out << "<polygon points=\"" << points_attribute(points) << "\" " << attributes << "/>\n";
}

void SvgWriter::path(std::string_view d, std::string_view attributes) {
  m_out << "<path d=\"" << d << "\" " << attributes << "/>\n";
}

void SvgWriter::circle(Vec2d centre, double radius, std::string_view attributes) {
  m_out << "<circle cx=\"" << format_number(centre.x, 2) << "\" cy=\"" << format_number(centre.y, 2) << "\" r=\""
        << format_number(radius, 2) << "\" " << attributes << "/>\n";
}

void SvgWriter::rect(Vec2d corner, Vec2d size, std::string_view attributes) {
  m_out << "<rect x=\"" << format_number(corner.x, 2) << "\" y=\"" << format_number(corner.y, 2) << "\" width=\""
        << format_number(size.x, 2) << "\" height=\"" << format_number(size.y, 2) << "\" " << attributes << "/>\n";
}

void SvgWriter::image(Vec2d corner, Vec2d size, std::string_view file_name, std::string_view attributes) {
  const std::string h = escape_xml(escape_uri_path(file_name));
  m_out << "<image xmlns:xlink=\"http://www.w3.org/1999/xlink\" x=\"" << format_number(corner.x, 2) << "\" y=\""
        << format_number(corner.y, 2) << "\" width=\"" << format_number(size.x, 2) << "\" height=\""
        << format_number(size.y, 2) << "\" href=\"" << h << "\" xlink:href=\"" << h << "\" " << attributes << "/>\n";
}

void SvgWriter::cross(Vec2d c, double h, std::string_view attributes) {
  m_out << "<path d=\"M" << format_number(c.x - h, 2) << ' ' << format_number(c.y - h, 2) << " L"
        << format_number(c.x + h, 2) << ' ' << format_number(c.y + h, 2) << " M" << format_number(c.x - h, 2) << ' '
        << format_number(c.y + h, 2) << " L" << format_number(c.x + h, 2) << ' ' << format_number(c.y - h, 2)
        << "\" fill=\"none\" " << attributes << "/>\n";
}

void SvgWriter::text(Vec2d at, std::string_view text, std::string_view attributes) {
  m_out << "<text x=\"" << format_number(at.x, 2) << "\" y=\"" << format_number(at.y, 2) << "\" " << attributes << '>'
        << escape_xml(text) << "</text>\n";
}

void SvgWriter::begin_group(std::string_view attributes) {
  m_out << "<g " << attributes << ">\n";
  ++m_open_groups;
}

void SvgWriter::end_group() {
  LR_CHECK(m_open_groups > 0);
  m_out << "</g>\n";
  --m_open_groups;
}

std::string SvgWriter::finish() {
  LR_CHECK(m_open_groups == 0);
  m_out << "</svg>\n";
  return m_out.str();
}

}  // namespace lr
