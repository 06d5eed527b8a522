# Benchmarks (FLEXSPACE_BUILD_BENCHMARKS=ON; Google Benchmark from Debian's libbenchmark-dev).
# See bench/README.md for the commands and the meaning of each figure.
if(NOT FLEXSPACE_HAVE_CONTROLLER)
  message(STATUS "flexspace benchmarks: controller sources missing, benchmarks not built")
  return()
endif()
find_package(benchmark REQUIRED)

# The same allocation counter as the tests (replaced operator new + malloc family).
set(FLEXSPACE_BENCH_ALLOC_COUNTER ${PROJECT_SOURCE_DIR}/tests/cpp/support/alloc_counter.cpp)

add_executable(flexspace_bench bench_flexspace.cpp ${FLEXSPACE_BENCH_ALLOC_COUNTER})
target_link_libraries(flexspace_bench PRIVATE flexspace::core benchmark::benchmark)
target_include_directories(flexspace_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/cpp)

add_executable(flexspace_latency latency.cpp ${FLEXSPACE_BENCH_ALLOC_COUNTER})
target_link_libraries(flexspace_latency PRIVATE flexspace::core)
target_include_directories(flexspace_latency PRIVATE ${PROJECT_SOURCE_DIR}/tests/cpp)

foreach(t flexspace_bench flexspace_latency)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${t} PRIVATE -Wall -Wextra)
  endif()
endforeach()
