add_library(lr_camera STATIC
  camera.cpp
  camera_factory.cpp
  camera_importance.cpp
  defocus_spot.cpp)
target_link_libraries(lr_camera PUBLIC lr_pupils lr_optics PRIVATE lr_warnings)
