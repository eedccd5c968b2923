# The real-Slurm test (docs/distributed.md): label `slurm`, so a run can leave it out with
# `ctest -LE slurm`. It installs slurm-wlm and munge when missing, starts its own munged,
# slurmctld and slurmd, renders through `lensrender slurm` and stops exactly what it started.
# It needs root (skipped, exit 77, otherwise, unless LR_REQUIRE_SLURM_TEST=1 makes that a failure).
add_executable(same_pixels same_pixels.cpp)
target_link_libraries(same_pixels PRIVATE PkgConfig::OIIO lr_warnings)
add_test(NAME Slurm.ShardedRenderOnARealClusterEqualsOneProcessAndReRunsFailedShards
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/slurm_test.sh $<TARGET_FILE:lensrender> $<TARGET_FILE:same_pixels>
                 ${PROJECT_SOURCE_DIR}/scenes/dof.gltf)
set_tests_properties(Slurm.ShardedRenderOnARealClusterEqualsOneProcessAndReRunsFailedShards PROPERTIES
                     LABELS slurm SKIP_RETURN_CODE 77 TIMEOUT 1200 RUN_SERIAL TRUE)
