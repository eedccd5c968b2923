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
