add_library(lr_io STATIC
  exr_channels.cpp
  image_io.cpp
  output_file.cpp)
target_link_libraries(lr_io
  PUBLIC lr_core
  PRIVATE PkgConfig::OIIO lr_warnings)
