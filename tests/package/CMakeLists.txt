# Packaging checks: the installed CMake package and the PlatformIO manifest.

if(RIDGELINE_INSTALL)
  # Install into a scratch prefix, then build and run a consumer through find_package() and
  # through add_subdirectory() (package_test.cmake).
  add_test(NAME ridgeline_package
    COMMAND ${CMAKE_COMMAND}
      -DRIDGELINE_SOURCE_DIR=${PROJECT_SOURCE_DIR}
      -DRIDGELINE_BINARY_DIR=${PROJECT_BINARY_DIR}
      -DRIDGELINE_CMAKE_INSTALL_DIR=${RIDGELINE_CMAKE_INSTALL_DIR}
      -DCOMPONENT=${RIDGELINE_INSTALL_COMPONENT}
      -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/package_test
      -DGENERATOR=${CMAKE_GENERATOR}
      -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
      -DBUILD_TYPE=${CMAKE_BUILD_TYPE}
      -P ${CMAKE_CURRENT_SOURCE_DIR}/package_test.cmake)
  set_tests_properties(ridgeline_package PROPERTIES LABELS package TIMEOUT 300)
endif()

# library.json: PlatformIO itself cannot be installed here, so check_library_json.py checks the
# manifest against PlatformIO's documented fields and builds a consumer from the exported files.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  # The calib/ headers need Eigen, which a PlatformIO project would get through lib_deps.
  set(RIDGELINE_DEPENDENCY_INCLUDES)
  if(TARGET Eigen3::Eigen)
    get_target_property(eigen_dirs Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
    foreach(d IN LISTS eigen_dirs)
      list(APPEND RIDGELINE_DEPENDENCY_INCLUDES "--dependency-include=${d}")
    endforeach()
  endif()
  add_test(NAME ridgeline_library_json
    COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_library_json.py
      --root ${PROJECT_SOURCE_DIR}
      --version ${PROJECT_VERSION}
      --cxx ${CMAKE_CXX_COMPILER}
      --work ${CMAKE_CURRENT_BINARY_DIR}/library_json_check
      ${RIDGELINE_DEPENDENCY_INCLUDES})
  set_tests_properties(ridgeline_library_json PROPERTIES LABELS package TIMEOUT 120)
else()
  message(WARNING "python3 not found: ridgeline_library_json is not registered "
                  "(scripts/setup-deps installs python3)")
endif()
