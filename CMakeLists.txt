cmake_minimum_required(VERSION 3.18)
project(flexspace VERSION 0.1.0 DESCRIPTION "Free-floating flexible space manipulator: dynamics and control" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(FLEXSPACE_BUILD_PYTHON "Build the pybind11 extension module" OFF)
option(FLEXSPACE_BUILD_TESTS "Build the C++ unit tests (needs GoogleTest: libgtest-dev)" OFF)
option(FLEXSPACE_BUILD_BENCHMARKS "Build the Google Benchmark suite (needs libbenchmark-dev)" OFF)
option(FLEXSPACE_BUILD_EXAMPLES "Build the C++ examples" OFF)
option(FLEXSPACE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
# Only the embeddable controller flexspace::control (and its own test): for flight builds, e.g.
# with -fno-exceptions -fno-rtti (preset no-exceptions). No simulator, no Python, no GoogleTest.
option(FLEXSPACE_CONTROL_ONLY "Build only the embeddable controller target flexspace::control" OFF)
if(FLEXSPACE_CONTROL_ONLY AND FLEXSPACE_BUILD_PYTHON)
  message(FATAL_ERROR "FLEXSPACE_CONTROL_ONLY builds no Python extension (it needs flexspace::core)")
endif()

# The system's Eigen first; for the Python build only, PyPI's (cmeel-eigen) when there is none.
include(cmake/flexspaceEigen.cmake)

if(FLEXSPACE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

include(GNUInstallDirs)
add_subdirectory(cpp)

# CMake package: find_package(flexspace CONFIG REQUIRED) + target flexspace::core, from an
# install prefix (`cmake --install build --prefix P`) or straight from this build tree
# (-Dflexspace_DIR=<build>). Everything is in install component "devel"; the wheel
# (pyproject.toml: install.components = ["python"]) never sees it. Not made at all when Eigen
# came from PyPI: that Eigen belongs to the Python build's environment (pip's temporary one,
# usually), so the package's find_dependency(Eigen3) would point at nothing.
if(FLEXSPACE_EIGEN_FROM_PYPI)
  message(STATUS "flexspace: no C++ CMake package in this build (its Eigen is the Python build's, from PyPI)")
else()
  include(CMakePackageConfigHelpers)
  set(FLEXSPACE_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/flexspace CACHE STRING
      "Install directory of flexspaceConfig.cmake, relative to the prefix")
  install(EXPORT flexspaceTargets NAMESPACE flexspace:: FILE flexspaceTargets.cmake
    DESTINATION ${FLEXSPACE_INSTALL_CMAKEDIR} COMPONENT devel)
  configure_package_config_file(cmake/flexspaceConfig.cmake.in
    ${CMAKE_CURRENT_BINARY_DIR}/flexspaceConfig.cmake
    INSTALL_DESTINATION ${FLEXSPACE_INSTALL_CMAKEDIR})
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/flexspaceConfigVersion.cmake
    VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/flexspaceConfig.cmake
    ${CMAKE_CURRENT_BINARY_DIR}/flexspaceConfigVersion.cmake
    DESTINATION ${FLEXSPACE_INSTALL_CMAKEDIR} COMPONENT devel)
  export(EXPORT flexspaceTargets NAMESPACE flexspace:: FILE ${CMAKE_CURRENT_BINARY_DIR}/flexspaceTargets.cmake)
endif()

if(FLEXSPACE_BUILD_PYTHON)
  add_subdirectory(python/bindings)
endif()
if(FLEXSPACE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests/cpp)
endif()
if(FLEXSPACE_BUILD_BENCHMARKS AND NOT FLEXSPACE_CONTROL_ONLY)
  add_subdirectory(bench)
endif()
if(FLEXSPACE_BUILD_EXAMPLES AND NOT FLEXSPACE_CONTROL_ONLY)
  add_subdirectory(examples)
endif()
