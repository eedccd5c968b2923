# The lens tools room: chromatic and bokeh studies, lens diagrams, plots and their SVG
# writer. Depends on the other three rooms; only the app and the tests link it.
add_library(lr_lens_tools STATIC
  chromatic.cpp
  ghosts.cpp
  lens_bokeh.cpp
  lens_diagram.cpp
  lens_plots.cpp
  svg.cpp)
target_link_libraries(lr_lens_tools PUBLIC lr_pupils lr_lens_files lr_optics PRIVATE lr_warnings TBB::tbb)
target_compile_options(lr_lens_tools PRIVATE -fno-math-errno -fno-trapping-math)
