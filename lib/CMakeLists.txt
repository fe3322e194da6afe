# Modules, dependencies pointing downward only (docs/architecture.md).
foreach(module core sfm features plot map synth localize experiment)
  add_subdirectory(${module})
endforeach()
