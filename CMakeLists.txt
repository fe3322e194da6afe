cmake_minimum_required(VERSION 3.25)
project(Sextant VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(SEXTANT_WERROR "Treat compiler warnings as errors" OFF)
option(SEXTANT_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(SEXTANT_BUILD_TESTS "Build the GoogleTest suites" ON)
option(SEXTANT_BUILD_BENCH "Build the benchmarks under bench/" ON)
option(SEXTANT_FUZZ "Build the libFuzzer targets (clang) with ASan and UBSan" OFF)
option(SEXTANT_TSAN "Build with ThreadSanitizer (the pipeline, DDS and daemon tests)" OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  # ccache hits across clones (CI builds a fresh clone in a new folder): paths under the tree
  # are hashed relative to it and the working directory is not hashed.
  set(launcher ${CMAKE_COMMAND} -E env CCACHE_BASEDIR=${CMAKE_SOURCE_DIR} CCACHE_NOHASHDIR=1
               ${CCACHE_PROGRAM})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${launcher})
  set(CMAKE_C_COMPILER_LAUNCHER ${launcher})
endif()
# Paths in debug info and __FILE__ relative to the source tree, so that two clones compile to
# the same objects (and gdb finds the sources from the tree's root).
add_compile_options(-ffile-prefix-map=${CMAKE_SOURCE_DIR}=.)

if(SEXTANT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "SEXTANT_FUZZ needs clang: configure with CC=clang-14 CXX=clang++-14")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  # The usual libFuzzer convention: lets the map reader skip its checksum, which random
  # mutations would otherwise never pass, so the fuzzer reaches the sections behind it.
  add_compile_definitions(FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION)
endif()

if(SEXTANT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  # GCC 12 with ASan at -O1 gives false positives: maybe-uninitialized inside libstdc++'s
  # <regex>, and mismatched-new-delete on the allocation tests' replacement operator new and
  # delete (which ASan checks at run time anyway). The release build keeps both warnings.
  add_compile_options(-Wno-maybe-uninitialized -Wno-mismatched-new-delete)
endif()

if(SEXTANT_TSAN)
  if(SEXTANT_SANITIZE)
    message(FATAL_ERROR "SEXTANT_TSAN and SEXTANT_SANITIZE cannot be combined")
  endif()
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()

# Instrumented builds are for the tests; the others are what scripts/package ships.
if(SEXTANT_SANITIZE OR SEXTANT_TSAN OR SEXTANT_FUZZ)
  set(SEXTANT_INSTRUMENTED ON)
else()
  set(SEXTANT_INSTRUMENTED OFF)
  # Debian's hardening for what ships: relocations read-only, every symbol bound at start.
  add_link_options(LINKER:-z,relro LINKER:-z,now)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(SextantHelpers)
# Installed where Debian puts packaged software (scripts/package, the unit's paths), unless
# the prefix is given.
if(CMAKE_INSTALL_PREFIX_INITIALIZED_TO_DEFAULT)
  set(CMAKE_INSTALL_PREFIX /usr CACHE PATH "Install prefix" FORCE)
endif()
# Debian's docs folder is named after the package (GNUInstallDirs would use PROJECT_NAME).
set(CMAKE_INSTALL_DOCDIR share/doc/sextant)
include(GNUInstallDirs)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs features2d calib3d flann)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(nanoflann REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)

# Version string of the build, shown by `sextant --version` and recorded in maps.
execute_process(COMMAND git describe --always --dirty --tags
                WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
                OUTPUT_VARIABLE SEXTANT_GIT_DESCRIBE OUTPUT_STRIP_TRAILING_WHITESPACE
                ERROR_QUIET)
if(NOT SEXTANT_GIT_DESCRIBE)
  set(SEXTANT_GIT_DESCRIBE "unknown")
endif()

if(SEXTANT_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()

add_subdirectory(lib)
add_subdirectory(tools)
add_subdirectory(daemon)
if(SEXTANT_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
if(SEXTANT_BUILD_TESTS)
  add_subdirectory(tests)
endif()

# Installed layout (FHS): programs in bin/ and sbin/, the unit in lib/systemd/system, the
# configuration in /etc/sextant, the IDL and docs under share/.
configure_file(systemd/sextant.service.in ${PROJECT_BINARY_DIR}/systemd/sextant.service @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/systemd/sextant.service
        DESTINATION ${CMAKE_INSTALL_PREFIX}/lib/systemd/system)
# The drop-in that secures the service (docs/daemon.md): shipped, not active.
configure_file(systemd/sextant-security.conf.in ${PROJECT_BINARY_DIR}/systemd/sextant-security.conf
               @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/systemd/sextant-security.conf
        DESTINATION ${CMAKE_INSTALL_DATADIR}/sextant/systemd)
install(FILES config/sextant.yaml DESTINATION ${CMAKE_INSTALL_FULL_SYSCONFDIR}/sextant)
install(FILES config/dds/sextant-loopback.xml config/dds/sextant-lan.xml
              config/dds/cyclone-loopback.xml
        DESTINATION ${CMAKE_INSTALL_FULL_SYSCONFDIR}/sextant/dds)
install(FILES idl/sextant.idl DESTINATION ${CMAKE_INSTALL_DATADIR}/sextant/idl)
install(DIRECTORY docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR} FILES_MATCHING PATTERN "*.md")
include(SextantPackage)
