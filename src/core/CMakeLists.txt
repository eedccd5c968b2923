add_library(lr_core STATIC
  error.cpp
  progress.cpp
  rng.cpp
  spectrum.cpp
  sampling.cpp
  transform.cpp)
target_include_directories(lr_core PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(lr_core PRIVATE lr_warnings)
