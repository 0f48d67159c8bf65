# cmake -P script run by CTest: installs ridgeline from the build tree into a fresh prefix,
# then configures, builds and runs tests/package/consumer against it, once through
# find_package(ridgeline) and once through add_subdirectory().
#
# Inputs (-D): RIDGELINE_SOURCE_DIR, RIDGELINE_BINARY_DIR, RIDGELINE_CMAKE_INSTALL_DIR (relative
#              to the prefix), WORK_DIR, COMPONENT,
#              GENERATOR, CXX_COMPILER, BUILD_TYPE.
foreach(var RIDGELINE_SOURCE_DIR RIDGELINE_BINARY_DIR RIDGELINE_CMAKE_INSTALL_DIR WORK_DIR COMPONENT
            GENERATOR CXX_COMPILER)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "package_test.cmake: -D${var}=... is required")
  endif()
endforeach()
if(NOT BUILD_TYPE)
  set(BUILD_TYPE Release)
endif()

function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "package test: ${what} failed (${rc})")
  endif()
endfunction()

set(prefix ${WORK_DIR}/prefix)
set(consumer ${RIDGELINE_SOURCE_DIR}/tests/package/consumer)
file(REMOVE_RECURSE ${WORK_DIR})

run("install" ${CMAKE_COMMAND} --install ${RIDGELINE_BINARY_DIR} --prefix ${prefix}
    --component ${COMPONENT})
foreach(f ${RIDGELINE_CMAKE_INSTALL_DIR}/ridgelineConfig.cmake
          ${RIDGELINE_CMAKE_INSTALL_DIR}/ridgelineConfigVersion.cmake
          ${RIDGELINE_CMAKE_INSTALL_DIR}/ridgelineTargets.cmake
          include/ridgeline/config.hpp)
  if(NOT EXISTS ${prefix}/${f})
    message(FATAL_ERROR "package test: the install lacks ${f}")
  endif()
endforeach()
# Every public header is installed.
file(GLOB_RECURSE headers RELATIVE ${RIDGELINE_SOURCE_DIR}/include
     ${RIDGELINE_SOURCE_DIR}/include/ridgeline/*.hpp)
foreach(h IN LISTS headers)
  if(NOT EXISTS ${prefix}/include/${h})
    message(FATAL_ERROR "package test: the install lacks include/${h}")
  endif()
endforeach()

set(common -G ${GENERATOR} -DCMAKE_CXX_COMPILER=${CXX_COMPILER} -DCMAKE_BUILD_TYPE=${BUILD_TYPE})

# 1. find_package against the install; the package registry is off so nothing else is found.
run("configure (find_package)" ${CMAKE_COMMAND} -S ${consumer} -B ${WORK_DIR}/find ${common}
    -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF
    -DRIDGELINE_EXPECTED_DIR=${prefix}/${RIDGELINE_CMAKE_INSTALL_DIR})
run("build (find_package)" ${CMAKE_COMMAND} --build ${WORK_DIR}/find)
run("run (find_package)" ${WORK_DIR}/find/consumer)

# 2. add_subdirectory of the source tree.
run("configure (add_subdirectory)" ${CMAKE_COMMAND} -S ${consumer} -B ${WORK_DIR}/subdir ${common}
    -DRIDGELINE_SOURCE_DIR=${RIDGELINE_SOURCE_DIR})
run("build (add_subdirectory)" ${CMAKE_COMMAND} --build ${WORK_DIR}/subdir)
run("run (add_subdirectory)" ${WORK_DIR}/subdir/consumer)

message(STATUS "package test: find_package and add_subdirectory consumers built and ran")
