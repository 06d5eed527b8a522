# Peer benchmarks (optional, never a build or test dependency): flexspace beside Pinocchio and
# MuJoCo on the rigid equivalent of the arm, in one Google Benchmark binary.
# Run bench/peers/run.sh; it finds the pip-installed `pin` and `mujoco` wheels.
cmake_minimum_required(VERSION 3.18)
project(flexspace_peers LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMEEL_PREFIX "" CACHE PATH "site-packages/cmeel.prefix of the pip 'pin' wheel")
set(MUJOCO_DIR "" CACHE PATH "site-packages/mujoco of the pip 'mujoco' wheel")

add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../.. flexspace EXCLUDE_FROM_ALL)
find_package(benchmark REQUIRED)

# Pinocchio's wheel: headers + libpinocchio_default; its CMake config would also need
# cmeel-eigen and cmeel-urdfdom-headers, so we take what we need from it by hand and compile
# against the same Debian Eigen as flexspace (one Eigen in the binary).
add_library(peer_pinocchio INTERFACE)
target_include_directories(peer_pinocchio SYSTEM INTERFACE ${CMEEL_PREFIX}/include)
target_compile_definitions(peer_pinocchio INTERFACE BOOST_MPL_LIMIT_LIST_SIZE=30 BOOST_MPL_LIMIT_VECTOR_SIZE=30
  BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS BOOST_FUSION_INVOKE_MAX_ARITY=12 PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION)
target_link_libraries(peer_pinocchio INTERFACE ${CMEEL_PREFIX}/lib/libpinocchio_default.so)

file(GLOB MUJOCO_LIB ${MUJOCO_DIR}/libmujoco.so*)
add_library(peer_mujoco INTERFACE)
target_include_directories(peer_mujoco SYSTEM INTERFACE ${MUJOCO_DIR}/include)
target_link_libraries(peer_mujoco INTERFACE ${MUJOCO_LIB})

add_executable(flexspace_peers peers.cpp)
target_link_libraries(flexspace_peers PRIVATE flexspace::core peer_pinocchio peer_mujoco benchmark::benchmark)
set_target_properties(flexspace_peers PROPERTIES BUILD_RPATH "${CMEEL_PREFIX}/lib;${MUJOCO_DIR}")
# The generalized-alpha closed-loop benchmarks (off to build this file against an older tree).
option(FLEXSPACE_PEERS_GENERALIZED_ALPHA "benchmark the generalized-alpha closed loop" ON)
if(FLEXSPACE_PEERS_GENERALIZED_ALPHA)
  target_compile_definitions(flexspace_peers PRIVATE FLEXSPACE_PEERS_GENERALIZED_ALPHA=1)
endif()
