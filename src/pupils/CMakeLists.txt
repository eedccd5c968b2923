# The pupils room: exit-pupil tables (where rays from a film point can leave through the
# rear element), their builder and the iris carving, and the entrance-pupil bounds (where
# the light tracer's joins enter the front element). Depends on optics.
add_library(lr_pupils STATIC
  entrance_pupil.cpp
  exit_pupil.cpp
  exit_pupil_build.cpp
  exit_pupil_iris.cpp)
target_link_libraries(lr_pupils PUBLIC lr_optics PRIVATE lr_warnings TBB::tbb)
target_compile_options(lr_pupils PRIVATE -fno-math-errno -fno-trapping-math)
