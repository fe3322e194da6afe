# The Debian package (scripts/package): man pages made from --help, the changelog and copyright
# that Debian expects beside the docs, and CPack's DEB generator with Depends from
# dpkg-shlibdeps. Included after the install rules of the programs.

# Package version: the project's, and for a commit that is not the release tag, the number of
# commits and the hash, so that apt sees every build of main as an upgrade of the previous one.
set(SEXTANT_PACKAGE_VERSION ${PROJECT_VERSION})
execute_process(COMMAND git describe --exact-match --tags HEAD
                WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} OUTPUT_VARIABLE release_tag
                OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE not_tagged)
execute_process(COMMAND git rev-list --count HEAD
                WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} OUTPUT_VARIABLE commit_count
                OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
execute_process(COMMAND git log -1 --format=%h%n%aD
                WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} OUTPUT_VARIABLE head_info
                OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
string(TIMESTAMP package_date "%a, %d %b %Y %H:%M:%S +0000" UTC)
if(head_info)
  string(REPLACE "\n" ";" head_info "${head_info}")
  list(GET head_info 0 head_hash)
  list(GET head_info 1 package_date)
  if(not_tagged OR NOT release_tag STREQUAL "v${PROJECT_VERSION}")
    string(APPEND SEXTANT_PACKAGE_VERSION "+git${commit_count}.${head_hash}")
  endif()
  if(SEXTANT_GIT_DESCRIBE MATCHES "-dirty$")
    string(APPEND SEXTANT_PACKAGE_VERSION ".dirty")
  endif()
endif()

set(SEXTANT_PACKAGE_MAINTAINER "Sextant developers <sextant-dev@example.org>"
    CACHE STRING "Maintainer field of the Debian package (name <address>)")
set(debian_dir ${PROJECT_SOURCE_DIR}/scripts/debian)
set(package_dir ${PROJECT_BINARY_DIR}/package)

# Man pages, from the programs' own --help (help2man). Not in sanitizer builds, whose programs
# are for the tests only.
find_program(HELP2MAN_PROGRAM help2man)
if(HELP2MAN_PROGRAM AND NOT SEXTANT_INSTRUMENTED)
  # sextant_manpage(NAME SECTION DESCRIPTION PROGRAM DEPENDS...):
  # ${package_dir}/man/<name>.<section>.gz, installed.
  function(sextant_manpage name section description program)
    set(page ${package_dir}/man/${name}.${section}.gz)
    set(include_file "")
    if(EXISTS ${debian_dir}/${name}.h2m)
      set(include_file ${debian_dir}/${name}.h2m)
    endif()
    # A cross build's programs run through its emulator (scripts/cross-run); scripts do not.
    set(runner "")
    if(CMAKE_CROSSCOMPILING_EMULATOR AND program MATCHES "^\\$<TARGET_FILE:")
      list(JOIN CMAKE_CROSSCOMPILING_EMULATOR " " emulator)
      set(runner ${CMAKE_COMMAND} -E env "SEXTANT_MANPAGE_RUNNER=${emulator}")
    endif()
    add_custom_command(
      OUTPUT ${page}
      COMMAND ${runner} ${PROJECT_SOURCE_DIR}/scripts/manpage ${program} ${name} ${section} ${description}
              ${PROJECT_VERSION} ${page} ${include_file}
      DEPENDS ${ARGN} ${PROJECT_SOURCE_DIR}/scripts/manpage ${include_file}
      COMMENT "Man page ${name}(${section})" VERBATIM)
    add_custom_target(${name}_manpage ALL DEPENDS ${page})
    install(FILES ${page} DESTINATION ${CMAKE_INSTALL_MANDIR}/man${section})
  endfunction()
  sextant_manpage(sextant 1 "camera localization against a prebuilt 3D keypoint map"
                  $<TARGET_FILE:sextant> sextant)
  sextant_manpage(sextantd 8 "camera tracker daemon: publishes the camera's pose over DDS"
                  $<TARGET_FILE:sextantd> sextantd)
  sextant_manpage(sextant-colmap-triangulate 1
                  "triangulate a COLMAP model from images with known poses"
                  ${PROJECT_SOURCE_DIR}/tools/colmap_triangulate
                  ${PROJECT_SOURCE_DIR}/tools/colmap_triangulate)
  sextant_manpage(sextant-colmap-register-queries 1
                  "register held-out query images with COLMAP, for comparison with Sextant"
                  ${PROJECT_SOURCE_DIR}/tools/colmap_register_queries
                  ${PROJECT_SOURCE_DIR}/tools/colmap_register_queries)
endif()

# Debian's changelog (one entry for this build) and copyright, installed beside the docs.
file(WRITE ${package_dir}/changelog
     "sextant (${SEXTANT_PACKAGE_VERSION}) unstable; urgency=medium\n\n"
     "  * Build of ${SEXTANT_GIT_DESCRIBE}; the history is the project's git log.\n\n"
     " -- ${SEXTANT_PACKAGE_MAINTAINER}  ${package_date}\n")
add_custom_command(
  OUTPUT ${package_dir}/changelog.gz
  COMMAND gzip -9nc ${package_dir}/changelog > ${package_dir}/changelog.gz
  DEPENDS ${package_dir}/changelog VERBATIM)
add_custom_target(debian_changelog ALL DEPENDS ${package_dir}/changelog.gz)
install(FILES ${package_dir}/changelog.gz ${debian_dir}/copyright
        DESTINATION ${CMAKE_INSTALL_DOCDIR})

# Every file under /etc is a conffile: dpkg keeps the operator's edits on upgrade.
set(conffiles "")
foreach(file sextant.yaml dds/sextant-loopback.xml dds/sextant-lan.xml dds/cyclone-loopback.xml)
  string(APPEND conffiles "${CMAKE_INSTALL_FULL_SYSCONFDIR}/sextant/${file}\n")
endforeach()
file(WRITE ${package_dir}/conffiles "${conffiles}")

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME sextant)
set(CPACK_PACKAGE_VERSION ${SEXTANT_PACKAGE_VERSION})
set(CPACK_PACKAGE_CONTACT ${SEXTANT_PACKAGE_MAINTAINER})
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
# A cross build packages for its target (CPack would ask the build machine's dpkg).
if(CMAKE_CROSSCOMPILING AND CMAKE_SYSTEM_PROCESSOR STREQUAL "aarch64")
  set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE arm64)
endif()
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# The scripts in bin/ run COLMAP (tools/colmap_triangulate); the rest needs nothing beyond the
# shared libraries.
set(CPACK_DEBIAN_PACKAGE_SUGGESTS colmap)
# `sextant view` serves three.js from Debian's package (no CDN); the rest of Sextant runs without.
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS libjs-three)
set(CPACK_DEBIAN_PACKAGE_DESCRIPTION
    "camera tracker: localizes a camera against a 3D keypoint map over DDS
Sextant keeps a prebuilt 3D keypoint map in memory (Lin et al. 2013), finds
the camera's pose in every frame from a V4L2 camera or a replay (SIFT,
KD-tree matching, RANSAC PnP) and publishes it on DDS with ROS 2 types and
topic names (geometry_msgs/PoseStamped), with latency and health.
.
This package holds sextantd (the daemon and its systemd unit, neither enabled
nor started), the sextant command line (map building, localization,
evaluation), the configuration in /etc/sextant, the IDL and the docs.")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA ${package_dir}/conffiles ${debian_dir}/postinst
                                       ${debian_dir}/prerm ${debian_dir}/postrm)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
set(CPACK_PACKAGE_DIRECTORY ${package_dir})
include(CPack)
