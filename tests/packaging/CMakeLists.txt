# A downstream project that uses an installed flexspace (Pinocchio's unittest/packaging idea):
#   cmake -S tests/packaging -B build/consumer -DCMAKE_PREFIX_PATH=<install prefix>
#   cmake --build build/consumer && build/consumer/flexspace_consumer
# It must only ever see the installed headers, library and CMake package; the library may be
# static or shared (BUILD_SHARED_LIBS of the flexspace build).
cmake_minimum_required(VERSION 3.18)
project(flexspace_consumer LANGUAGES CXX)

find_package(flexspace 0.1 CONFIG REQUIRED)
message(STATUS "flexspace ${flexspace_VERSION} from ${flexspace_DIR}")

add_executable(flexspace_consumer main.cpp)
target_link_libraries(flexspace_consumer PRIVATE flexspace::core)
# The consumer checks flexspace/version.hpp against the version find_package found.
target_compile_definitions(flexspace_consumer PRIVATE FLEXSPACE_EXPECTED_VERSION="${flexspace_VERSION}")
