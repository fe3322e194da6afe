# Cross-compiling for arm64 (the camera box) with Debian's aarch64-linux-gnu-g++ against a
# sysroot of Debian 12's arm64 packages (scripts/cross-build makes it and passes
# -DSEXTANT_SYSROOT). Programs built here run under qemu-user through scripts/cross-run, which
# CTest and gtest_discover_tests use as the emulator.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)
# Cached, for the scripts that read a build's cache (scripts/package, tests/install).
set(SEXTANT_TARGET_TRIPLE aarch64-linux-gnu CACHE STRING "the cross build's target (multiarch name)")
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)

set(SEXTANT_SYSROOT "$ENV{SEXTANT_SYSROOT}" CACHE PATH "the arm64 sysroot (scripts/cross-build)")
if(NOT IS_DIRECTORY "${SEXTANT_SYSROOT}/usr/include")
  message(FATAL_ERROR "SEXTANT_SYSROOT '${SEXTANT_SYSROOT}' is not a sysroot: make one with "
                      "scripts/cross-build arm64 --sysroot-only")
endif()
set(CMAKE_SYSROOT ${SEXTANT_SYSROOT})
# Try-compiles see the same sysroot.
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES SEXTANT_SYSROOT)

# Libraries, headers and CMake packages from the sysroot only; programs (fastddsgen, node,
# help2man) from the build machine.
set(CMAKE_FIND_ROOT_PATH ${SEXTANT_SYSROOT})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
set(ENV{PKG_CONFIG_SYSROOT_DIR} ${SEXTANT_SYSROOT})
set(ENV{PKG_CONFIG_LIBDIR}
    "${SEXTANT_SYSROOT}/usr/lib/aarch64-linux-gnu/pkgconfig:${SEXTANT_SYSROOT}/usr/share/pkgconfig")

get_filename_component(sextant_source_dir "${CMAKE_CURRENT_LIST_DIR}/../.." ABSOLUTE)
set(CMAKE_CROSSCOMPILING_EMULATOR ${sextant_source_dir}/scripts/cross-run;arm64)

# Debian's multiarch library folder (GNUInstallDirs picks it only when not cross-compiling).
set(CMAKE_INSTALL_LIBDIR lib/aarch64-linux-gnu CACHE PATH "object code libraries" FORCE)
