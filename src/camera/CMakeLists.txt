add_library(lr_camera STATIC
  camera.cpp
  camera_factory.cpp)
target_link_libraries(lr_camera PUBLIC lr_lens PRIVATE lr_warnings)
