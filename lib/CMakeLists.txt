# Modules, dependencies pointing downward only (docs/architecture.md).
foreach(module core sfm features plot map localize)
  add_subdirectory(${module})
endforeach()
