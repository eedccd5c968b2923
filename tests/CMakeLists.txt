# Each area has its own folder with its own CMakeLists.txt.
function(lr_add_test_executable name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE GTest::gtest_main lr_warnings)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)  # support/
  gtest_discover_tests(${name} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} DISCOVERY_TIMEOUT 60)
endfunction()

add_subdirectory(unit)
add_subdirectory(lens)
add_subdirectory(camera)
add_subdirectory(pupil)
add_subdirectory(bench)
add_subdirectory(scene)
add_subdirectory(io)
add_subdirectory(render)
add_subdirectory(cli)
add_subdirectory(experiments)
add_subdirectory(tools)
