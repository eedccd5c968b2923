# Experiments (issue 5) and the shipped scenes. Python tests use only the standard library.
find_program(LR_PYTHON3 python3)
if(LR_PYTHON3)
  # The committed scenes match their generator, and pass an independent structural check.
  add_test(NAME SceneFiles.MatchGenerator
           COMMAND ${LR_PYTHON3} scripts/make_scenes.py --check
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  add_test(NAME SceneFiles.AreStructurallyValid
           COMMAND ${LR_PYTHON3} scripts/check_scene.py scenes/dof.gltf scenes/furnace.gltf
                   scenes/focus_chart.gltf scenes/dof.obj
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
endif()

# Lens drawings and charts (issue 5, "Pictures of the lens").
add_executable(lens_drawing_cli lens_drawing_cli.cpp)
target_link_libraries(lens_drawing_cli PRIVATE lr_lens_commands lr_warnings)
lr_add_test_executable(test_lens_drawings lens_diagram_test.cpp)
target_link_libraries(test_lens_drawings PRIVATE lr_lens_tools)
if(LR_PYTHON3)
  # The SVGs and CSVs through the command line, parsed with a real XML parser.
  add_test(NAME LensDrawings.SvgAndCsvFromTheCommandLine
           COMMAND ${LR_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/check_lens_svgs.py $<TARGET_FILE:lens_drawing_cli>
                   ${CMAKE_CURRENT_BINARY_DIR}/lens_drawings
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
endif()
if(LR_PYTHON3 AND TARGET lensrender)
  add_test(NAME LensDrawings.SvgAndCsvFromLensrender
           COMMAND ${LR_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/check_lens_svgs.py $<TARGET_FILE:lensrender>
                   ${CMAKE_CURRENT_BINARY_DIR}/lens_drawings_lensrender
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
endif()
# The camera experiments as tests: sharpness peak at the predicted focus, irradiance against
# stop area, autofocus on the focus chart (renders through the built executable).
if(TARGET lensrender)
  lr_add_test_executable(test_experiments experiments_test.cpp)
  target_link_libraries(test_experiments PRIVATE lr_lens_tools lr_io PkgConfig::OIIO)
  target_compile_definitions(test_experiments PRIVATE LR_LENSRENDER_BINARY="$<TARGET_FILE:lensrender>"
                                                      LR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(test_experiments lensrender)
endif()
