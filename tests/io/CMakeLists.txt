lr_add_test_executable(test_image_io image_io_test.cpp)
target_link_libraries(test_image_io PRIVATE lr_io PkgConfig::OIIO)
