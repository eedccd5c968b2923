# The Python module's tests (pytest, docs/python.md), run by CTest. Two helpers give them
# what the module must match without going through it: the CLI's EXR read by OpenImageIO,
# and rays traced by the C++ tracers.
add_executable(python_test_exr_dump exr_dump.cpp)
target_link_libraries(python_test_exr_dump PRIVATE lr_io lr_warnings)
add_executable(python_test_trace trace_reference.cpp)
target_link_libraries(python_test_trace PRIVATE lr_lens_commands lr_warnings)

foreach(part lens render)
  add_test(NAME python_${part} COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider
                                        ${CMAKE_CURRENT_SOURCE_DIR}/test_${part}.py)
  set_tests_properties(python_${part} PROPERTIES
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;LR_LENSRENDER=$<TARGET_FILE:lensrender>;LR_EXR_DUMP=$<TARGET_FILE:python_test_exr_dump>;LR_TRACE_REFERENCE=$<TARGET_FILE:python_test_trace>")
endforeach()
