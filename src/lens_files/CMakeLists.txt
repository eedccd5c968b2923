# The lens files room: the pbrt/axpos/ISET table, Zemax and JSON readers, the JSON writer,
# the row checks they share, and the dispatch by format. Depends on optics.
add_library(lr_lens_files STATIC
  coating_file.cpp
  lens_checks.cpp
  lens_file.cpp
  lens_json.cpp
  lens_text.cpp
  table_file.cpp
  zemax_file.cpp)
target_link_libraries(lr_lens_files PUBLIC lr_optics PRIVATE lr_warnings nlohmann_json::nlohmann_json)
target_compile_options(lr_lens_files PRIVATE -fno-math-errno -fno-trapping-math)
