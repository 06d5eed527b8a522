file(GLOB FLEXSPACE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(flexspace_core STATIC ${FLEXSPACE_SOURCES})
add_library(flexspace::core ALIAS flexspace_core)
set_target_properties(flexspace_core PROPERTIES OUTPUT_NAME flexspace POSITION_INDEPENDENT_CODE ON EXPORT_NAME core)
target_compile_features(flexspace_core PUBLIC cxx_std_17)
target_include_directories(flexspace_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(flexspace_core PUBLIC Eigen3::Eigen)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(flexspace_core PRIVATE -Wall -Wextra -Wpedantic)
endif()
