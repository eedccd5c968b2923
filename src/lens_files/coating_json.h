// Coatings in JSON (lenses/FORMAT.md "Coatings"), for the JSON lens reader and writer and
// coating files; internal to lens_files (it exposes nlohmann::json).
#pragma once
#include <nlohmann/json.hpp>

#include <functional>
#include <string>

#include "optics/coating.h"

namespace lr {

// A coating value: "none", "single" (MgF2 a quarter wave at 550 nm), "multi" (the
// quarter-half-quarter design), or {"name": text (optional), "layers": [layer, ...]} with
// each layer {"index": n, "thickness_nm": d} or {"index": n, "quarter_waves": q,
// "design_wavelength_nm": l} (d = q l / (4 n)), air side first. `fail(where, message)`
// reports an error at the JSON pointer `where` below `at` and does not return.
using JsonFail = std::function<void(const std::string& where, const std::string& message)>;
Coating coating_from_json(const nlohmann::json& value, const std::string& at, const JsonFail& fail);
nlohmann::json coating_to_json(const Coating& coating);

}  // namespace lr
