lr_add_test_executable(test_accel accel_test.cpp)
target_link_libraries(test_accel PRIVATE lr_scene)
lr_add_test_executable(test_gltf gltf_test.cpp)
target_link_libraries(test_gltf PRIVATE lr_scene lr_io)
