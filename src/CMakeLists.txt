# One static library per stage; links follow the data flow of ../shared/DESIGN.md §1:
# core <- lens <- camera; core <- scene; camera + scene <- render; core <- io; app -> all.
add_subdirectory(core)
add_subdirectory(lens)
add_subdirectory(camera)
add_subdirectory(scene)
add_subdirectory(render)
add_subdirectory(io)
add_subdirectory(app)
