find_package(Python REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)
file(GLOB FLEXSPACE_BINDING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
pybind11_add_module(_core MODULE ${FLEXSPACE_BINDING_SOURCES})
target_link_libraries(_core PRIVATE flexspace::core)
# Which Eigen this module was built with (see cmake/flexspaceEigen.cmake): _core.eigen_source.
set_property(SOURCE module.cpp APPEND PROPERTY COMPILE_DEFINITIONS "FLEXSPACE_EIGEN_SOURCE=\"${FLEXSPACE_EIGEN_SOURCE}\"")
install(TARGETS _core LIBRARY DESTINATION flexspace COMPONENT python)
