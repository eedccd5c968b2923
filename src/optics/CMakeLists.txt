# The optics room: surfaces, glass and dispersion, the iris, the lens system and its scalar
# and 64-ray tracers, first-order data and focusing. Depends on core only.
add_library(lr_optics STATIC
  coating.cpp
  glass.cpp
  index_table.cpp
  iris.cpp
  lens_analysis.cpp
  lens_system.cpp
  prescription.cpp
  shipped_data.cpp
  surface.cpp)
target_link_libraries(lr_optics PUBLIC lr_core PRIVATE lr_warnings)
# Last place shipped_lens_directory looks for the shipped lenses: the source tree.
target_compile_definitions(lr_optics PRIVATE LR_SOURCE_LENS_DIR="${PROJECT_SOURCE_DIR}/lenses")
# The tracer never reads errno or floating-point exception flags; without these, GCC keeps a
# branch around every sqrt and cannot vectorise trace_from_film_batch (no value changes).
# The other three lens rooms compile with them too, as the single lens library did.
target_compile_options(lr_optics PRIVATE -fno-math-errno -fno-trapping-math)
