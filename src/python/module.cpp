// The Python module lensrender (docs/python.md): the lens tools and the render command of the
// CLI as Python calls, returning numpy arrays. Bindings only (../shared/DESIGN.md §8): every
// check, every message and every number comes from the same library functions as the CLI's.
#include "python/bindings.h"

PYBIND11_MODULE(lensrender, m) {
  m.doc() = "lensrender: a path tracer whose camera is a real lens (Kolb, Mitchell, Hanrahan 1995).";
  m.attr("__version__") = LR_VERSION;
  lr::python::add_error_translation(m);
  lr::python::add_lens(m);
  lr::python::add_render(m);
}
