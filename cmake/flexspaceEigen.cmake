# Which Eigen flexspace builds against.
#
# First choice: an Eigen CMake package that CMake finds by itself (Debian's libeigen3-dev, or one
# named with -DEigen3_DIR=<dir> / CMAKE_PREFIX_PATH). That is the one C++ users of
# find_package(flexspace) get again through find_dependency(Eigen3) in flexspaceConfig.cmake.
#
# Python build only (FLEXSPACE_BUILD_PYTHON): when there is none, the Eigen of the build
# requirement cmeel-eigen (PyPI, header-only, listed in pyproject.toml), so that `pip install .`
# needs nothing but a compiler and Python. Its CMake package lives under
# <site-packages>/cmeel.prefix, which CMake does not search; the build's own Python says where.
#
# Sets Eigen3::Eigen, FLEXSPACE_EIGEN_FROM_PYPI (ON for the fallback) and FLEXSPACE_EIGEN_SOURCE
# (what the extension module reports: "system <include dir>" or "PyPI cmeel-eigen").

# A previous configure's PyPI Eigen is cached in Eigen3_DIR: forget it, so that this search is
# for the system's Eigen only and the PyPI one is found again below (at this build's path).
if(Eigen3_DIR MATCHES "cmeel\\.prefix")
  unset(Eigen3_DIR CACHE)
endif()
find_package(Eigen3 3.4 CONFIG QUIET)
set(FLEXSPACE_EIGEN_FROM_PYPI OFF)

if(NOT TARGET Eigen3::Eigen AND FLEXSPACE_BUILD_PYTHON)
  find_package(Python COMPONENTS Interpreter QUIET)
  if(Python_Interpreter_FOUND)
    execute_process(
      COMMAND "${Python_EXECUTABLE}" -c
        "import importlib.metadata as m; print(m.distribution('cmeel-eigen').locate_file('cmeel.prefix'))"
      RESULT_VARIABLE _flexspace_cmeel_rc
      OUTPUT_VARIABLE _flexspace_cmeel_prefix
      OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
    if(_flexspace_cmeel_rc EQUAL 0 AND IS_DIRECTORY "${_flexspace_cmeel_prefix}")
      find_package(Eigen3 3.4 CONFIG QUIET PATHS "${_flexspace_cmeel_prefix}" NO_DEFAULT_PATH)
      if(TARGET Eigen3::Eigen)
        set(FLEXSPACE_EIGEN_FROM_PYPI ON)
      endif()
    endif()
  endif()
endif()

if(NOT TARGET Eigen3::Eigen)
  if(FLEXSPACE_BUILD_PYTHON)
    set(_flexspace_eigen_pypi_hint
        "Or let the Python build use Eigen from PyPI:  python3 -m pip install cmeel-eigen\n"
        "(`pip install .` does this itself unless it is run with --no-build-isolation).\n")
  endif()
  message(FATAL_ERROR
    "flexspace needs Eigen 3.4 and did not find it.\n"
    "On Debian/Ubuntu install it with:  apt-get update && apt-get install -y libeigen3-dev\n"
    "Elsewhere, point CMake at Eigen3Config.cmake with -DEigen3_DIR=<dir> (or its prefix in CMAKE_PREFIX_PATH).\n"
    ${_flexspace_eigen_pypi_hint})
endif()

get_target_property(_flexspace_eigen_include Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
if(FLEXSPACE_EIGEN_FROM_PYPI)
  # pip's build isolation installs cmeel-eigen into a new temporary environment for every build:
  # compiled against that path, a second `pip install .` would see new headers and rebuild every
  # object. The headers are copied into the build folder instead (as pybind11's are, see
  # python/bindings/CMakeLists.txt); configure_file rewrites a file only when its content changes,
  # so the same Eigen keeps its timestamps and the objects stay up to date.
  set(_flexspace_eigen_copy ${CMAKE_BINARY_DIR}/eigen-include)
  foreach(_dir IN LISTS _flexspace_eigen_include)
    if(EXISTS "${_dir}/Eigen/Core")
      file(GLOB_RECURSE _flexspace_eigen_headers RELATIVE ${_dir} ${_dir}/Eigen/*)
      foreach(_header IN LISTS _flexspace_eigen_headers)
        configure_file(${_dir}/${_header} ${_flexspace_eigen_copy}/${_header} COPYONLY)
      endforeach()
      set_target_properties(Eigen3::Eigen PROPERTIES INTERFACE_INCLUDE_DIRECTORIES ${_flexspace_eigen_copy})
      set(_flexspace_eigen_include ${_flexspace_eigen_copy})
      break()
    endif()
  endforeach()
  set(FLEXSPACE_EIGEN_SOURCE "PyPI cmeel-eigen")
  message(STATUS "flexspace: Eigen ${Eigen3_VERSION}, PyPI cmeel-eigen (no system Eigen found): ${_flexspace_eigen_include}")
else()
  set(FLEXSPACE_EIGEN_SOURCE "system ${_flexspace_eigen_include}")
  message(STATUS "flexspace: Eigen ${Eigen3_VERSION}, ${FLEXSPACE_EIGEN_SOURCE}")
endif()
