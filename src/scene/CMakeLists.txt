add_library(lr_scene STATIC
  accel.cpp
  gltf_compression.cpp
  load_gltf.cpp
  load_obj.cpp
  load_scene.cpp
  texture.cpp
  tinygltf_impl.cpp)
# tinyobjloader::tinyobjloader is the float build (the _double target defines TINYOBJLOADER_USE_DOUBLE).
target_link_libraries(lr_scene
  PUBLIC lr_core lr_io
  PRIVATE embree tinyobjloader::tinyobjloader draco::draco meshoptimizer::meshoptimizer nlohmann_json::nlohmann_json
          lr_warnings)
# tinygltf's header only: tinygltf_impl.cpp compiles its implementation (libdraco.so exports
# another tinygltf, tinygltf_impl.h), without stb_image (images go through OpenImageIO); every
# file that includes tiny_gltf.h sees the same options. It is built without the sanitizers and
# libFuzzer's coverage, as libtinygltf.so was: the hardening builds test our validation of what
# tinygltf hands over, not tinygltf's parser.
target_include_directories(lr_scene SYSTEM PRIVATE $<TARGET_PROPERTY:TinyGLTF::TinyGLTF,INTERFACE_INCLUDE_DIRECTORIES>)
target_compile_definitions(lr_scene PRIVATE TINYGLTF_NO_STB_IMAGE TINYGLTF_NO_STB_IMAGE_WRITE)
if(LR_SANITIZE OR LR_FUZZ)
  set_source_files_properties(tinygltf_impl.cpp PROPERTIES COMPILE_OPTIONS -fno-sanitize=all)
endif()
