#include "lens_files/coating_file.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "lens_files/coating_json.h"

namespace lr {

namespace {

using nlohmann::json;

bool positive_finite(const json& v) { return v.is_number() && std::isfinite(v.get<double>()) && v.get<double>() > 0; }

// Line and column of a byte offset (1-based).
FileLoc location_of(const std::string& path, const std::string& text, size_t offset) {
  int line = 1, column = 1;
  for (size_t i = 0; i < std::min(offset, text.size()); ++i) {
    if (text[i] == '\n') ++line, column = 1;
    else ++column;
  }
  return {path, line, column};
}

}  // namespace

Coating coating_from_json(const json& value, const std::string& at, const JsonFail& fail) {
  if (value.is_string()) {
    const std::string name = value.get<std::string>();
    if (name == "none") return Coating{.layers = {}, .name = "none"};
    if (name == "single") return single_layer_coating();
    if (name == "multi") return quarter_half_quarter_coating();
    fail(at, "expected \"none\", \"single\", \"multi\" or an object with \"layers\", found " + value.dump());
  }
  if (!value.is_object()) fail(at, "expected \"none\", \"single\", \"multi\" or an object with \"layers\"");
  for (const auto& [key, v] : value.items())
    if (key != "name" && key != "layers") fail(at + "/" + key, "unknown key (expected \"name\" and \"layers\")");
  Coating c;
  c.name = "layers";
  if (value.contains("name")) {
    if (!value["name"].is_string()) fail(at + "/name", "expected a string");
    c.name = value["name"].get<std::string>();
  }
  const auto it = value.find("layers");
  if (it == value.end() || !it->is_array()) fail(at, "expected \"layers\": an array of layers (air side first)");
  if (it->size() > 64) fail(at + "/layers", "at most 64 layers");
  for (size_t k = 0; k < it->size(); ++k) {
    const std::string where = at + "/layers/" + std::to_string(k);
    const json& l = (*it)[k];
    if (!l.is_object()) fail(where, "expected an object with \"index\" and \"thickness_nm\" or \"quarter_waves\"");
    for (const auto& [key, v] : l.items())
      if (key != "index" && key != "thickness_nm" && key != "quarter_waves" && key != "design_wavelength_nm")
        fail(where + "/" + key, "unknown key");
    if (!l.contains("index") || !l["index"].is_number() || !(l["index"].get<double>() >= 1) ||
        !std::isfinite(l["index"].get<double>()))
      fail(where + "/index", "expected the layer's refractive index, a number >= 1");
    const double n = l["index"].get<double>();
    double thickness_nm;
    if (l.contains("thickness_nm")) {
      if (l.contains("quarter_waves")) fail(where, "give \"thickness_nm\" or \"quarter_waves\", not both");
      if (!positive_finite(l["thickness_nm"])) fail(where + "/thickness_nm", "expected a positive number of nm");
      thickness_nm = l["thickness_nm"].get<double>();
    } else {
      if (!l.contains("quarter_waves") || !positive_finite(l["quarter_waves"]))
        fail(where, "expected \"thickness_nm\" or a positive \"quarter_waves\"");
      if (!l.contains("design_wavelength_nm") || !positive_finite(l["design_wavelength_nm"]))
        fail(where + "/design_wavelength_nm", "\"quarter_waves\" needs a positive \"design_wavelength_nm\"");
      thickness_nm = l["quarter_waves"].get<double>() * l["design_wavelength_nm"].get<double>() / (4.0 * n);
    }
    c.layers.push_back({n, thickness_nm});
  }
  return c;
}

json coating_to_json(const Coating& coating) {
  if (coating.bare()) return "none";
  json layers = json::array();
  for (const CoatingLayer& l : coating.layers) layers.push_back({{"index", l.index}, {"thickness_nm", l.thickness_nm}});
  return {{"name", coating.name}, {"layers", layers}};
}

bool is_builtin_coating(const std::string& value) { return value == "none" || value == "single" || value == "multi"; }

Coating coating_for_option(const std::string& value) {
  if (is_builtin_coating(value)) {
    const JsonFail fail = [](const std::string&, const std::string& m) { throw InputError::for_option("--coating", m); };
    return coating_from_json(json(value), "", fail);
  }
  std::error_code ec;
  if (!std::filesystem::exists(value, ec))
    throw InputError::for_option("--coating", "expected none, single, multi or a coating file; no such file: " +
                                                  quote_input(value));
  if (!std::filesystem::is_regular_file(value, ec)) throw InputError(FileLoc{value}, "not a regular file");
  std::ifstream in(value, std::ios::binary);
  std::stringstream buffer;
  buffer << in.rdbuf();
  if (!in) throw InputError(FileLoc{value}, "cannot read file");
  const std::string text = buffer.str();
  json root;
  try {
    root = json::parse(text);
  } catch (const json::exception& e) {
    const size_t at = dynamic_cast<const json::parse_error*>(&e) ? dynamic_cast<const json::parse_error&>(e).byte : 0;
    throw InputError(location_of(value, text, at == 0 ? 0 : at - 1), std::string("invalid JSON: ") + e.what());
  }
  const JsonFail fail = [&](const std::string& where, const std::string& m) {
    throw InputError(FileLoc{value}, (where.empty() ? "" : where + ": ") + m);
  };
  Coating c = coating_from_json(root, "", fail);
  if (c.name == "layers") c.name = std::filesystem::path(value).filename().string();
  return c;
}

}  // namespace lr
