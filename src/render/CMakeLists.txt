add_library(lr_render STATIC
  accumulator.cpp
  aov.cpp
  film.cpp
  integrator.cpp
  light_tracer.cpp
  bdpt.cpp
  manifold.cpp
  manifold_joins.cpp
  lights.cpp
  dielectric.cpp
  glass_albedo_table.cpp
  materials.cpp
  renderer.cpp)
target_link_libraries(lr_render PUBLIC lr_camera lr_scene PRIVATE TBB::tbb lr_warnings)
