add_library(lr_scene STATIC
  accel.cpp
  load_gltf.cpp
  load_obj.cpp
  load_scene.cpp
  texture.cpp)
# tinyobjloader::tinyobjloader is the float build (the _double target defines TINYOBJLOADER_USE_DOUBLE).
target_link_libraries(lr_scene
  PUBLIC lr_core lr_io
  PRIVATE embree TinyGLTF::TinyGLTF tinyobjloader::tinyobjloader lr_warnings)
