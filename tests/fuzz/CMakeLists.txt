# libFuzzer targets, one per parser (-DSEXTANT_FUZZ=ON with clang; scripts/fuzz builds and runs
# them). Without SEXTANT_FUZZ each links a plain driver that replays the files it is given, so
# the targets build (with the project's warnings) in every configuration.
function(sextant_fuzz_target name source)
  add_executable(fuzz_${name} ${source})
  target_link_libraries(fuzz_${name} PRIVATE ${ARGN})
  sextant_set_warnings(fuzz_${name})
  if(SEXTANT_FUZZ)
    target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  else()
    target_sources(fuzz_${name} PRIVATE replay_main.cc)
  endif()
endfunction()

# The two COLMAP targets share one source.
sextant_fuzz_target(colmap_text fuzz_colmap.cc sextant::sfm)
sextant_fuzz_target(colmap_binary fuzz_colmap.cc sextant::sfm)
target_compile_definitions(fuzz_colmap_binary PRIVATE SEXTANT_FUZZ_BINARY)
sextant_fuzz_target(bundler fuzz_bundler.cc sextant::sfm)
sextant_fuzz_target(ply fuzz_ply.cc sextant::sfm)
sextant_fuzz_target(map_file fuzz_map_file.cc sextant::map)
sextant_fuzz_target(text_lists fuzz_text_lists.cc sextant::evaluation sextant::capture)
sextant_fuzz_target(config fuzz_config.cc sextantd_lib)  # the daemon's YAML config

# In the ordinary suite each target replays its committed seeds and the inputs that once broke
# it (regressions/<target>/, one file per finding), under the sanitizers in the ASan build.
if(NOT SEXTANT_FUZZ)
  foreach(target colmap_text colmap_binary bundler ply map_file text_lists config)
    file(GLOB inputs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/seeds/${target}/*
         ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${target}/*)
    if(target STREQUAL "config")
      list(APPEND inputs ${PROJECT_SOURCE_DIR}/config/sextant.yaml)
    endif()
    if(inputs)
      add_test(NAME fuzz/${target} COMMAND fuzz_${target} ${inputs})
      set_tests_properties(fuzz/${target} PROPERTIES LABELS fuzz)
    endif()
  endforeach()
endif()
