# Exit-pupil sampling benchmark (issue 4); not a test: run `pupil_bench [samples]` from the repository root.
add_executable(pupil_bench pupil_bench.cpp)
target_link_libraries(pupil_bench PRIVATE lr_camera lr_lens_files lr_warnings)
# Lens tracing benchmark (issue 2): `lens_bench [rays_per_lens] [lens files...]`, ns per traced ray.
add_executable(lens_bench lens_bench.cpp)
target_link_libraries(lens_bench PRIVATE lr_lens_tools lr_warnings)
# Image comparison for scripts/bench-pupil: `exr_compare IMAGE REFERENCE [block_px]`, RMSE and z-tests as JSON.
add_executable(exr_compare exr_compare.cpp)
target_link_libraries(exr_compare PRIVATE lr_io lr_warnings)
# Embree-only ray rate (issue 22, scripts/bench-rays): `ray_bench SCENE [rays] [threads...]`, JSON on stdout.
add_executable(ray_bench ray_bench.cpp)
target_link_libraries(ray_bench PRIVATE lr_scene embree TBB::tbb lr_warnings)
