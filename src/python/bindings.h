// The parts of the Python module lensrender (module.cpp), one file each.
#pragma once
#include <string>

#include <pybind11/pybind11.h>

namespace lr::python {

namespace py = pybind11;

// lensrender's input errors (InputError, a rejected option) become ValueError with the
// CLI's text ("file:line:col: what is wrong", "--option: why").
void add_error_translation(py::module_& m);
// lensrender.Lens.
void add_lens(py::module_& m);
// lensrender.render.
void add_render(py::module_& m);

// A JSON document as the CLI prints it, as Python objects (json.loads).
py::object from_json(const std::string& json);

}  // namespace lr::python
