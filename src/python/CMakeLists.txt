# The Python module `lensrender` (docs/python.md): bindings of the render run
# (app/render_command.h run_render) and of the lens tools, nothing of its own. Built into
# build/python, so that `PYTHONPATH=build/python python3 -c "import lensrender"` works.
pybind11_add_module(lensrender_python MODULE NO_EXTRAS  # no LTO: the link of every library stays short
  module.cpp
  python_errors.cpp
  python_lens.cpp
  python_render.cpp)
set_target_properties(lensrender_python PROPERTIES OUTPUT_NAME lensrender
                                                   LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python)
target_link_libraries(lensrender_python PRIVATE lr_app lr_warnings)
