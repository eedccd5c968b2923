lr_add_test_executable(test_core core_test.cpp spectrum_test.cpp error_message_test.cpp)
target_link_libraries(test_core PRIVATE lr_core)
