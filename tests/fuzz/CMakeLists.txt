# Fuzz targets (issue 14): one file per parser, each defining LLVMFuzzerTestOneInput and
# calling the program's own entry points. Every build links each with replay_main.cpp into
# fuzz_NAME_replay, which CTest runs over the seed corpus (seeds/NAME) and every input that
# ever crashed (regressions/NAME), so a crash, once found, is a test in every build. With
# -DLR_FUZZ=ON (clang) each is also linked with libFuzzer as fuzz_NAME: scripts/fuzz.
set(LR_FUZZ_TARGETS lens_file gltf obj config sweep slurm_script)
foreach(name IN LISTS LR_FUZZ_TARGETS)
  add_executable(fuzz_${name}_replay fuzz_${name}.cpp replay_main.cpp)
  target_link_libraries(fuzz_${name}_replay PRIVATE lr_app lr_warnings)
  add_test(NAME fuzz_${name}_replay
           COMMAND fuzz_${name}_replay ${CMAKE_CURRENT_SOURCE_DIR}/seeds/${name}
                   ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
  set_tests_properties(fuzz_${name}_replay PROPERTIES LABELS fuzz)
  if(LR_FUZZ)
    add_executable(fuzz_${name} fuzz_${name}.cpp)
    target_link_libraries(fuzz_${name} PRIVATE lr_app lr_warnings)
    target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer-no-link)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  endif()
endforeach()
