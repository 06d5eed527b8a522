# Whether the controller layer's sources are present (tests, examples and benchmarks that need a
# Controller or a ClosedLoop are built only then).
set(FLEXSPACE_HAVE_CONTROLLER ON)
foreach(src trajectory nominal_model rbf_network controller closed_loop)
  if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/${src}.cpp)
    set(FLEXSPACE_HAVE_CONTROLLER OFF)
  endif()
endforeach()
set(FLEXSPACE_HAVE_CONTROLLER ${FLEXSPACE_HAVE_CONTROLLER} PARENT_SCOPE)
message(STATUS "flexspace: controller layer sources present: ${FLEXSPACE_HAVE_CONTROLLER}")

file(GLOB FLEXSPACE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
# The embeddable controller, flexspace::control: the control law and its safety layer, the
# configuration reader, the nominal model it estimates with (and the dynamics under it). No
# simulator, batch runner, integrators or stop flag; builds with -fno-exceptions -fno-rtti (its
# error-code entry points never throw). flexspace::core is the rest on top of it.
set(FLEXSPACE_CONTROL_SOURCE_NAMES params data mode_shapes model dynamics trajectory nominal_model rbf_network
    controller observer_lqr output_feedback config_io)
set(FLEXSPACE_CONTROL_SOURCES "")
foreach(name ${FLEXSPACE_CONTROL_SOURCE_NAMES})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/${name}.cpp)
    list(APPEND FLEXSPACE_CONTROL_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/${name}.cpp)
  endif()
endforeach()
list(REMOVE_ITEM FLEXSPACE_SOURCES ${FLEXSPACE_CONTROL_SOURCES})
# Static or shared as BUILD_SHARED_LIBS says (default static), except that the Python extension
# always embeds a static core: the wheel ships one module, not a library beside it.
if(FLEXSPACE_BUILD_PYTHON)
  set(FLEXSPACE_LIBRARY_TYPE STATIC)
else()
  set(FLEXSPACE_LIBRARY_TYPE "")
endif()

# flexspace/version.hpp from the project version, in the build tree and installed with the headers.
set(FLEXSPACE_GENERATED_INCLUDE ${CMAKE_CURRENT_BINARY_DIR}/include)
configure_file(${PROJECT_SOURCE_DIR}/cmake/version.hpp.in ${FLEXSPACE_GENERATED_INCLUDE}/flexspace/version.hpp @ONLY)

function(flexspace_library target output_name export_name)
  add_library(${target} ${FLEXSPACE_LIBRARY_TYPE} ${ARGN})
  set_target_properties(${target} PROPERTIES OUTPUT_NAME ${output_name} POSITION_INDEPENDENT_CODE ON
    EXPORT_NAME ${export_name} VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
  target_compile_features(${target} PUBLIC cxx_std_17)
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<BUILD_INTERFACE:${FLEXSPACE_GENERATED_INCLUDE}>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(${target} PUBLIC Eigen3::Eigen)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic)
  endif()
endfunction()

flexspace_library(flexspace_control flexspace_control control ${FLEXSPACE_CONTROL_SOURCES})
add_library(flexspace::control ALIAS flexspace_control)
set(FLEXSPACE_EXPORTED_TARGETS flexspace_control)
if(NOT FLEXSPACE_CONTROL_ONLY)
  flexspace_library(flexspace_core flexspace core ${FLEXSPACE_SOURCES})
  add_library(flexspace::core ALIAS flexspace_core)
  target_link_libraries(flexspace_core PUBLIC flexspace_control)
  list(APPEND FLEXSPACE_EXPORTED_TARGETS flexspace_core)
endif()

# Installation (component "devel"; the Python wheel installs component "python" only, so none of
# this reaches the wheel). Headers keep their layout: include/flexspace/...
install(TARGETS ${FLEXSPACE_EXPORTED_TARGETS} EXPORT flexspaceTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT devel
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT devel
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT devel
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/include/flexspace
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT devel
  FILES_MATCHING PATTERN "*.hpp")
install(FILES ${FLEXSPACE_GENERATED_INCLUDE}/flexspace/version.hpp
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/flexspace COMPONENT devel)
install(FILES ${PROJECT_SOURCE_DIR}/LICENSE DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT devel)
