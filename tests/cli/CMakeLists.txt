# Unit tests of the app's pieces (sweep specs, output names, contact sheet).
lr_add_test_executable(test_app_units app_units_test.cpp)
target_link_libraries(test_app_units PRIVATE lr_app)
target_compile_definitions(test_app_units PRIVATE LR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# End-to-end runs of the built executable on tiny scenes written by the tests.
lr_add_test_executable(test_cli cli_test.cpp hardening_cli_test.cpp output_safety_test.cpp echo_escape_test.cpp)
target_link_libraries(test_cli PRIVATE lr_lens_tools PkgConfig::OIIO nlohmann_json::nlohmann_json)
target_compile_definitions(test_cli PRIVATE LR_LENSRENDER_BINARY="$<TARGET_FILE:lensrender>"
                                            LR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_cli lensrender)

# Shards, merge, checkpoints, resume and interrupts through the executable (docs/distributed.md).
lr_add_test_executable(test_distributed distributed_test.cpp)
target_link_libraries(test_distributed PRIVATE PkgConfig::OIIO)
target_compile_definitions(test_distributed PRIVATE LR_LENSRENDER_BINARY="$<TARGET_FILE:lensrender>"
                                                    LR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_distributed lensrender)

# Options and configs that must be refused with a message (issue 27), through the executable.
lr_add_test_executable(test_cli_options options_cli_test.cpp)
target_link_libraries(test_cli_options PRIVATE PkgConfig::OIIO)
target_compile_definitions(test_cli_options PRIVATE LR_LENSRENDER_BINARY="$<TARGET_FILE:lensrender>"
                                                    LR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_cli_options lensrender)

# Scene files as exporters write them, and framing options (issue 23), through the executable.
lr_add_test_executable(test_cli_scenes scene_files_cli_test.cpp)
target_link_libraries(test_cli_scenes PRIVATE PkgConfig::OIIO)
target_compile_definitions(test_cli_scenes PRIVATE LR_LENSRENDER_BINARY="$<TARGET_FILE:lensrender>"
                                                   LR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_cli_scenes lensrender)
