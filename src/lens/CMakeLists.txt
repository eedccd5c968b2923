add_library(lr_lens STATIC
  lens_file.cpp
  lens_system.cpp
  lens_analysis.cpp
  exit_pupil.cpp
  lens_diagram.cpp
  lens_plots.cpp
  svg.cpp)
target_link_libraries(lr_lens PUBLIC lr_core PRIVATE lr_warnings TBB::tbb)
# Last place resolve_lens_path looks for the shipped lenses: the source tree.
target_compile_definitions(lr_lens PRIVATE LR_SOURCE_LENS_DIR="${PROJECT_SOURCE_DIR}/lenses")
