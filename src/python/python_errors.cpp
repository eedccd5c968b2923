#include <CLI/CLI.hpp>

#include "core/error.h"
#include "python/bindings.h"

namespace lr::python {

void add_error_translation(py::module_&) {
  py::register_exception_translator([](std::exception_ptr error) {
    try {
      if (error) std::rethrow_exception(error);
    } catch (const InputError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const CLI::ParseError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });
}

py::object from_json(const std::string& json) { return py::module_::import("json").attr("loads")(json); }

}  // namespace lr::python
