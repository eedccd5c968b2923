# Generator of src/render/glass_albedo_table.cpp (run by hand; see the file's header).
add_executable(make_glass_albedo_table make_glass_albedo_table.cpp)
target_link_libraries(make_glass_albedo_table PRIVATE lr_render lr_warnings)
