# libFuzzer targets, one per parser (-DSEXTANT_FUZZ=ON with clang; scripts/fuzz builds and runs
# them). Without SEXTANT_FUZZ each links a plain driver that replays the files it is given, so
# the targets build (with the project's warnings) in every configuration.
set(SEXTANT_FUZZ_TARGETS colmap_text colmap_binary ply map_file text_lists)
foreach(name ${SEXTANT_FUZZ_TARGETS})
  # The two COLMAP targets share one source.
  string(REGEX REPLACE "^colmap_(text|binary)$" "colmap" source ${name})
  add_executable(fuzz_${name} fuzz_${source}.cc)
  target_link_libraries(fuzz_${name} PRIVATE sextant::sfm sextant::map sextant::localize)
  sextant_set_warnings(fuzz_${name})
  if(SEXTANT_FUZZ)
    target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  else()
    target_sources(fuzz_${name} PRIVATE replay_main.cc)
  endif()
endforeach()
target_compile_definitions(fuzz_colmap_binary PRIVATE SEXTANT_FUZZ_BINARY)
