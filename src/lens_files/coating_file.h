// The coating of --coating: none, single, multi (coating_json.h) or a JSON coating file
// (lenses/FORMAT.md "Coatings"). Throws InputError naming --coating or file:line:col.
#pragma once
#include <string>

#include "optics/coating.h"

namespace lr {

Coating coating_for_option(const std::string& value);
// none, single or multi: a value of --coating that names no file.
bool is_builtin_coating(const std::string& value);

}  // namespace lr
