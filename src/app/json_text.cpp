#include "app/json_text.h"

#include <cmath>
#include <cstdio>

#include "core/error.h"

namespace lr {

std::string json_string(const std::string& s) {
  // Nothing that acts on a terminal leaves raw: C0 controls and DEL as \u escapes, C1
  // controls (U+0080..U+009F; U+009B is CSI) too, and a byte that is not UTF-8 read as
  // Latin-1 (so the output is valid JSON whatever the lens file's encoding).
  auto escape = [](unsigned code) {
    char buf[16];
    std::snprintf(buf, sizeof buf, "\\u%04x", code);
    return std::string(buf);
  };
  std::string out = "\"";
  for (size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c >= 0x80) {
      const size_t n = utf8_sequence_length(s, i);
      const unsigned second = n == 2 ? static_cast<unsigned char>(s[i + 1]) : 0;
      if (n == 0) out += escape(c);
      else if (c == 0xc2 && second <= 0x9f) out += escape(second);
      else out.append(s, i, n);
      i += n == 0 ? 1 : n;
      continue;
    }
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\r': out += "\\r"; break;
      case '\t': out += "\\t"; break;
      case '\b': out += "\\b"; break;
      case '\f': out += "\\f"; break;
      default:
        if (c < 0x20 || c == 0x7f) out += escape(c);
        else out += char(c);
    }
    ++i;
  }
  return out + "\"";
}

std::string json_number(double v, int digits) {
  if (!std::isfinite(v)) return "null";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

}  // namespace lr
