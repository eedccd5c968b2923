lr_add_test_executable(test_lens glass_test.cpp index_table_test.cpp chromatic_test.cpp lens_file_test.cpp
  patent_lenses_test.cpp lens_system_test.cpp lens_analysis_test.cpp iris_test.cpp surface_test.cpp zemax_file_test.cpp
  lens_json_test.cpp lens_hardening_test.cpp lens_input_test.cpp lens_reflections_test.cpp ghosts_test.cpp)
target_link_libraries(test_lens PRIVATE lr_lens_tools)

# The lens commands and the ray dump: lr_lens_commands needs only the lens rooms and image
# I/O (--aperture-mask files are read with OpenImageIO), not the renderer.
lr_add_test_executable(test_lens_commands lens_commands_test.cpp lens_tool_options_test.cpp)
target_link_libraries(test_lens_commands PRIVATE lr_lens_commands)
