add_library(lr_lens STATIC
  glass.cpp
  index_table.cpp
  chromatic.cpp
  lens_file.cpp
  lens_checks.cpp
  lens_json.cpp
  zemax_file.cpp
  iris.cpp
  lens_system.cpp
  lens_analysis.cpp
  exit_pupil.cpp
  exit_pupil_build.cpp
  exit_pupil_iris.cpp
  lens_diagram.cpp
  lens_plots.cpp
  lens_bokeh.cpp
  surface.cpp
  svg.cpp)
target_link_libraries(lr_lens PUBLIC lr_core PRIVATE lr_warnings TBB::tbb nlohmann_json::nlohmann_json)
# Last place resolve_lens_path looks for the shipped lenses: the source tree.
target_compile_definitions(lr_lens PRIVATE LR_SOURCE_LENS_DIR="${PROJECT_SOURCE_DIR}/lenses")
# The tracer never reads errno or floating-point exception flags; without these, GCC keeps a
# branch around every sqrt and cannot vectorise trace_from_film_batch (no value changes).
target_compile_options(lr_lens PRIVATE -fno-math-errno -fno-trapping-math)
