lr_add_test_executable(test_pupil pupil_test.cpp iris_pupil_test.cpp spectral_pupil_test.cpp)
target_link_libraries(test_pupil PRIVATE lr_camera lr_lens_files)
lr_add_test_executable(test_pupil_render pupil_render_test.cpp)
target_link_libraries(test_pupil_render PRIVATE lr_render lr_lens_tools)
# Dense survival survey (a tool, not a test): build/tests/pupil/pupil_survey, run from the repo root.
add_executable(pupil_survey pupil_survey.cpp)
target_link_libraries(pupil_survey PRIVATE lr_lens_tools lr_warnings)
