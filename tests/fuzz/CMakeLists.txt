# libFuzzer targets, one per parser (-DSEXTANT_FUZZ=ON with clang; scripts/fuzz builds and runs
# them). Each also links into a plain replay driver when SEXTANT_FUZZ is off, so that the
# corpora's crash reproducers run as ordinary tests.
set(SEXTANT_FUZZ_TARGETS colmap_text colmap_binary ply map_file text_lists)
foreach(name ${SEXTANT_FUZZ_TARGETS})
  add_executable(fuzz_${name} fuzz_${name}.cc)
  target_link_libraries(fuzz_${name} PRIVATE sextant::sfm sextant::map sextant::localize)
  if(SEXTANT_FUZZ)
    target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  else()
    target_sources(fuzz_${name} PRIVATE replay_main.cc)
  endif()
endforeach()
