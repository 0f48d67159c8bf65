# ridgeline-head: the Linux sensor head firmware (issue #6). A static library (the head class,
# used by the benchmark) and the executable. Needs the port layer and the calibration (Eigen),
# and the io library (ridgeline::io) for PGM frames and calibration files.
set(RIDGELINE_HEAD_WARNINGS -Wall -Wextra -Wpedantic -Werror)

# The web page (--http, src/web_server.*) needs libmicrohttpd (libmicrohttpd-dev, in
# scripts/setup-deps' base group): a sensor head should have its page, so a native build without
# the library stops here and says what to install; RIDGELINE_HEAD_WEB=OFF (the default when
# cross compiling) builds the head without the page, and --http then says so.
if(CMAKE_CROSSCOMPILING)
  set(RIDGELINE_HEAD_WEB_DEFAULT OFF)
else()
  set(RIDGELINE_HEAD_WEB_DEFAULT ON)
endif()
option(RIDGELINE_HEAD_WEB "Build ridgeline-head's web page (--http; needs libmicrohttpd)" ${RIDGELINE_HEAD_WEB_DEFAULT})
if(RIDGELINE_HEAD_WEB)
  find_package(PkgConfig QUIET)
  if(PkgConfig_FOUND)
    pkg_check_modules(MICROHTTPD IMPORTED_TARGET GLOBAL libmicrohttpd)
  endif()
  if(NOT MICROHTTPD_FOUND)
    message(FATAL_ERROR "ridgeline-head's web page needs libmicrohttpd (and pkg-config): install libmicrohttpd-dev "
                        "(scripts/setup-deps), or configure with -DRIDGELINE_HEAD_WEB=OFF for a head without the page")
  endif()
  # The page's files as byte arrays in a generated header (cmake/embed_web.cmake).
  set(RIDGELINE_WEB_FILES ${CMAKE_CURRENT_SOURCE_DIR}/web/index.html ${CMAKE_CURRENT_SOURCE_DIR}/web/app.js
                          ${CMAKE_CURRENT_SOURCE_DIR}/web/style.css)
  set(RIDGELINE_WEB_HEADER ${CMAKE_CURRENT_BINARY_DIR}/generated/web_assets.hpp)
  add_custom_command(OUTPUT ${RIDGELINE_WEB_HEADER}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/generated
    COMMAND ${CMAKE_COMMAND} -DOUTPUT=${RIDGELINE_WEB_HEADER} "-DFILES=${RIDGELINE_WEB_FILES}"
            -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_web.cmake
    DEPENDS ${RIDGELINE_WEB_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_web.cmake
    COMMENT "Embedding the head's web page" VERBATIM)
  set(RIDGELINE_WEB_SOURCES src/web_server.cpp ${RIDGELINE_WEB_HEADER})
else()
  set(RIDGELINE_WEB_SOURCES src/web_server_none.cpp)
endif()

add_library(ridgeline_head_lib STATIC src/head.cpp src/options.cpp src/scan_session.cpp
  src/trigger.cpp src/commands.cpp src/links.cpp src/web_store.cpp ${RIDGELINE_WEB_SOURCES})
# Issue 16: the per-scan preview pictures (--preview-dir), drawn on a thread of their own.
find_package(Threads REQUIRED)
target_sources(ridgeline_head_lib PRIVATE src/preview_writer.cpp)
target_link_libraries(ridgeline_head_lib PUBLIC Threads::Threads)
target_include_directories(ridgeline_head_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ridgeline_head_lib PUBLIC ridgeline_port_linux ridgeline::calib ridgeline::io)
if(RIDGELINE_HEAD_WEB)
  # The generated header, and io/src for the strict JSON reader of the io library (internal there).
  target_include_directories(ridgeline_head_lib PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated
                                                        ${PROJECT_SOURCE_DIR}/io/src)
  target_link_libraries(ridgeline_head_lib PRIVATE PkgConfig::MICROHTTPD)
endif()
target_compile_options(ridgeline_head_lib PRIVATE ${RIDGELINE_HEAD_WARNINGS})

add_executable(ridgeline_head src/main.cpp)
set_target_properties(ridgeline_head PROPERTIES OUTPUT_NAME ridgeline-head)
target_link_libraries(ridgeline_head PRIVATE ridgeline_head_lib)
target_compile_options(ridgeline_head PRIVATE ${RIDGELINE_HEAD_WARNINGS})

if(RIDGELINE_INSTALL)
  install(TARGETS ridgeline_head RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT ridgeline_tools)
endif()
