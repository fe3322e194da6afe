# sextant::view: `sextant view`, a web page and a Foxglove WebSocket server (one port, one
# protocol) fed with poses, status and map points.
find_path(WEBSOCKETPP_INCLUDE_DIR websocketpp/server.hpp REQUIRED)
find_path(ASIO_INCLUDE_DIR asio.hpp REQUIRED)
set(SEXTANT_THREE_DIR /usr/share/javascript/three CACHE PATH
    "three.js as Debian's libjs-three installs it (build/three.min.js, examples/js/controls/)")

# websocketpp 0.8.2 does not compile as C++20 (template-id constructors): its one translation
# unit is C++17, behind src/web_transport.h.
add_library(sextant_view_transport STATIC src/web_transport.cc)
set_target_properties(sextant_view_transport PROPERTIES CXX_STANDARD 17
                                                        POSITION_INDEPENDENT_CODE ON)
target_include_directories(sextant_view_transport SYSTEM PRIVATE ${WEBSOCKETPP_INCLUDE_DIR}
                                                                 ${ASIO_INCLUDE_DIR})
target_link_libraries(sextant_view_transport PRIVATE sextant::core Threads::Threads)
sextant_set_warnings(sextant_view_transport)
if(SEXTANT_TSAN)
  # asio's fenced blocks use std::atomic_thread_fence, which GCC warns ThreadSanitizer does not
  # model (-Wtsan); the view is not among the threaded suites TSan runs (pipeline, dds).
  target_compile_options(sextant_view_transport PRIVATE -Wno-tsan)
endif()

sextant_add_library(view
  SOURCES src/foxglove_protocol.cc src/messages.cc src/view_server.cc src/web_files.cc
  DEPS sextant::dds sextant::core
  PRIVATE_DEPS sextant_view_transport nlohmann_json::nlohmann_json spdlog::spdlog fmt::fmt)
# The page is found beside an installed program (<prefix>/share/sextant/view), else in this
# source tree.
set_source_files_properties(src/web_files.cc PROPERTIES COMPILE_DEFINITIONS
  "SEXTANT_INSTALL_DATADIR=\"${CMAKE_INSTALL_DATADIR}\";SEXTANT_VIEW_SOURCE_WEB_DIR=\"${CMAKE_CURRENT_SOURCE_DIR}/web\";SEXTANT_THREE_DIR=\"${SEXTANT_THREE_DIR}\"")
install(DIRECTORY web/ DESTINATION ${CMAKE_INSTALL_DATADIR}/sextant/view)
