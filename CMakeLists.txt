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
target_compile_options(lr_warnings INTERFACE -Wall -Wextra $<$<CXX_COMPILER_ID:GNU>:-Wno-restrict>
                                             $<$<BOOL:${LR_WERROR}>:-Werror>)

# Hardening builds (issue 14; .ci/run, scripts/fuzz). LR_SANITIZE: AddressSanitizer and
# UndefinedBehaviorSanitizer in every target, any report fatal. LR_FUZZ (clang): libFuzzer's
# coverage instrumentation in the libraries the fuzz targets reach (per library: see below)
# and the fuzz_NAME targets in tests/fuzz.
option(LR_SANITIZE "Build with -fsanitize=address,undefined (reports abort)" OFF)
option(LR_FUZZ "Build the libFuzzer targets (clang)" OFF)
if(LR_SANITIZE)
  # Line tables are all a report's stack trace needs (file:line per frame); full debug
  # information would only make the compile and link of the clang tree in CI slower.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
                      $<IF:$<CXX_COMPILER_ID:Clang>,-gline-tables-only,-g1>)
  add_link_options(-fsanitize=address,undefined -fno-sanitize-recover=all)
endif()
if(LR_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "LR_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
  endif()
endif()

# The Python module (src/python, docs/python.md): a shared extension that links the static
# libraries, so they are built position independent. An extension built with ASan/UBSan or
# libFuzzer's instrumentation cannot be loaded by the uninstrumented python3, so those trees
# leave it out.
if(LR_SANITIZE OR LR_FUZZ)
  set(lr_python_default OFF)
else()
  set(lr_python_default ON)
endif()
option(LR_BUILD_PYTHON "Build the Python module lensrender into build/python (pybind11)" ${lr_python_default})
if(LR_BUILD_PYTHON)
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
endif()

# ---- dependencies: Debian packages (scripts/setup installs them) ----
find_package(embree 3 REQUIRED CONFIG)
find_package(TBB REQUIRED CONFIG)
find_package(TinyGLTF REQUIRED CONFIG)
find_package(tinyobjloader REQUIRED CONFIG)
find_package(CLI11 REQUIRED CONFIG)
find_package(nlohmann_json 3 REQUIRED CONFIG)
# Compressed glTF meshes (KHR_draco_mesh_compression, EXT_meshopt_compression). Both Debian
# packages ship CMake configs: draco::draco is libdraco.so (draco::draco_static the .a),
# meshoptimizer::meshoptimizer libmeshoptimizer.so. libdraco.so exports a tinygltf of its
# own, which is why lr_scene compiles tinygltf's implementation in (src/scene/load_gltf.cpp).
find_package(draco REQUIRED CONFIG)
find_package(meshoptimizer REQUIRED CONFIG)
find_package(Threads REQUIRED)
# OpenImageIO's CMake config on Debian 12 names /usr/include/opencv4, which only exists
# with OpenCV installed; pkg-config has no such problem.
find_package(PkgConfig REQUIRED)
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)

if(LR_BUILD_PYTHON)
  # Debian's python3, whose numpy, pytest and matplotlib scripts/setup installs, before
  # another python3 that comes first on PATH (pyenv, a virtualenv): -DPython3_EXECUTABLE=...
  # picks another.
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 2.10 REQUIRED CONFIG)
endif()

add_compile_definitions(LR_VERSION="${PROJECT_VERSION}")

add_subdirectory(src)

# libFuzzer's coverage, per library, by what the fuzzers need from it. The parsers (lens
# files, scenes, configs, sweeps, Slurm scripts) get all of it: edge counters plus the
# comparison and indirect-call traces that lead a fuzzer through a grammar. The lens and
# pupil code the lens-file fuzzer reaches after parsing (LensSystem, analysis, exit-pupil
# tables) gets edge counters only: the traces cost a call per integer comparison, which made
# every test of a shared tree 3-4x slower (71 against 19 CPU-s for one exit-pupil test), and
# its branches depend on the parsed numbers, not on bytes to be matched. The renderer (core,
# camera, render, io, the scene's BVH and textures), which no fuzzer reaches, goes without.
# So one clang tree serves both the sanitizer tests and the fuzzers (.ci/run).
if(LR_FUZZ)
  foreach(parser_library IN ITEMS lr_lens_files lr_app lr_lens_commands)
    target_compile_options(${parser_library} PRIVATE -fsanitize=fuzzer-no-link)
  endforeach()
  set(scene_parsers load_gltf.cpp load_obj.cpp load_scene.cpp gltf_compression.cpp)
  list(TRANSFORM scene_parsers PREPEND ${PROJECT_SOURCE_DIR}/src/scene/)
  set_source_files_properties(${scene_parsers} DIRECTORY src/scene PROPERTIES COMPILE_OPTIONS -fsanitize=fuzzer-no-link)
  foreach(analysis_library IN ITEMS lr_optics lr_pupils lr_lens_tools)
    target_compile_options(${analysis_library} PRIVATE -fsanitize-coverage=inline-8bit-counters,pc-table)
  endforeach()
endif()

if(LR_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  include(GoogleTest)
  add_subdirectory(tests)
endif()
