cmake_minimum_required(VERSION 3.22)
project(lensrender VERSION 0.1.0 LANGUAGES CXX)

# Release with -O3 unless the user asks otherwise.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(LR_WERROR "Treat warnings as errors (CI)" OFF)
option(LR_BUILD_TESTS "Build the test suite" ON)
# lensrender is built from source where it runs; the host's vector units give a few per cent
# more samples/s on the benchmark scene (2-7% measured, within run-to-run noise of ~10% here).
option(LR_NATIVE "Optimise for the building machine's CPU (-march=native)" ON)
if(LR_NATIVE)
  add_compile_options(-march=native)
endif()

add_library(lr_warnings INTERFACE)
# -Wno-restrict: GCC 12 at -O3 reports false positives inside std::string (GCC bug 105329).
target_compile_options(lr_warnings INTERFACE -Wall -Wextra -Wno-restrict $<$<BOOL:${LR_WERROR}>:-Werror>)

# ---- dependencies: Debian packages (scripts/setup installs them) ----
find_package(embree 3 REQUIRED CONFIG)
find_package(TBB REQUIRED CONFIG)
find_package(TinyGLTF REQUIRED CONFIG)
find_package(tinyobjloader REQUIRED CONFIG)
find_package(CLI11 REQUIRED CONFIG)
find_package(nlohmann_json 3 REQUIRED CONFIG)
find_package(Threads REQUIRED)
# OpenImageIO's CMake config on Debian 12 names /usr/include/opencv4, which only exists
# with OpenCV installed; pkg-config has no such problem.
find_package(PkgConfig REQUIRED)
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)

add_compile_definitions(LR_VERSION="${PROJECT_VERSION}")

add_subdirectory(src)

if(LR_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  include(GoogleTest)
  add_subdirectory(tests)
endif()
