# One static library per stage; links follow the data flow of ../shared/DESIGN.md §1:
# core <- optics <- (lens_files, pupils) <- lens_tools; optics + pupils <- camera; core <- scene;
# camera + scene <- render; core <- io; app -> all.
add_subdirectory(core)
add_subdirectory(optics)
add_subdirectory(lens_files)
add_subdirectory(pupils)
add_subdirectory(lens_tools)
add_subdirectory(camera)
add_subdirectory(scene)
add_subdirectory(render)
add_subdirectory(io)
add_subdirectory(app)
if(LR_BUILD_PYTHON)
  add_subdirectory(python)  # the Python module lensrender, into build/python (docs/python.md)
endif()
