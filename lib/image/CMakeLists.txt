# Images into grey: PNG (libpng) and JPEG (libturbojpeg) in the process, everything else
# through the OpenCV codecs plugin, so that no program links imgcodecs or videoio for them.
pkg_check_modules(LIBPNG REQUIRED IMPORTED_TARGET libpng)
pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)
sextant_add_library(image
  SOURCES src/gray.cc src/image_files.cc src/gray_decoder.cc src/opencv_codecs.cc
  DEPS sextant::core opencv_core
  PRIVATE_DEPS opencv_imgproc PkgConfig::LIBPNG PkgConfig::TURBOJPEG fmt::fmt ${CMAKE_DL_LIBS})
set(SEXTANT_PLUGIN_DIR ${CMAKE_INSTALL_LIBDIR}/sextant)
set_source_files_properties(src/opencv_codecs.cc PROPERTIES COMPILE_DEFINITIONS
  "SEXTANT_INSTALL_LIBDIR=\"${CMAKE_INSTALL_LIBDIR}\";SEXTANT_PLUGIN_BUILD_DIR=\"${CMAKE_CURRENT_BINARY_DIR}\"")

add_library(sextant_opencv_codecs MODULE plugin/opencv_codecs_plugin.cc src/gray.cc)
target_include_directories(sextant_opencv_codecs PRIVATE include)
target_link_libraries(sextant_opencv_codecs PRIVATE opencv_core opencv_imgproc opencv_imgcodecs
                                                    opencv_videoio)
set_target_properties(sextant_opencv_codecs PROPERTIES PREFIX "lib" CXX_VISIBILITY_PRESET hidden)
sextant_set_warnings(sextant_opencv_codecs)
install(TARGETS sextant_opencv_codecs LIBRARY DESTINATION ${SEXTANT_PLUGIN_DIR})
# Every program that can decode images loads the plugin when it must: build it with them.
add_dependencies(sextant_image sextant_opencv_codecs)
