# C++ unit tests (GoogleTest, Debian libgtest-dev), run by ctest.

# The embeddable controller alone (flexspace::control, error-code entry points, no GoogleTest):
# built in every test build, and the only test of a FLEXSPACE_CONTROL_ONLY build (preset
# no-exceptions: -fno-exceptions -fno-rtti).
add_executable(flexspace_test_control_embedded test_control_embedded.cpp)
target_link_libraries(flexspace_test_control_embedded PRIVATE flexspace::control)
target_compile_definitions(flexspace_test_control_embedded PRIVATE FLEXSPACE_EXAMPLES_DIR="${PROJECT_SOURCE_DIR}/examples")
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(flexspace_test_control_embedded PRIVATE -Wall -Wextra)
endif()
add_test(NAME control_embedded COMMAND flexspace_test_control_embedded)
set_tests_properties(control_embedded PROPERTIES LABELS cpp TIMEOUT 120)
if(FLEXSPACE_CONTROL_ONLY)
  return()
endif()

find_package(GTest REQUIRED)
include(GoogleTest)

set(FLEXSPACE_ALLOC_COUNTER ${CMAKE_CURRENT_SOURCE_DIR}/support/alloc_counter.cpp CACHE INTERNAL "")

function(flexspace_add_gtest name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE flexspace::core GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  if(FLEXSPACE_HAVE_CONTROLLER)
    target_compile_definitions(${name} PRIVATE FLEXSPACE_HAVE_CONTROLLER=1)
  endif()
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${name} PRIVATE -Wall -Wextra)
  endif()
  # PRE_TEST: the test list is read when ctest runs, not at build time.
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 30
    PROPERTIES LABELS cpp TIMEOUT 120)
endfunction()

flexspace_add_gtest(flexspace_test_plant test_plant.cpp)
if(FLEXSPACE_HAVE_CONTROLLER)  # the umbrella header includes the controller layer
  flexspace_add_gtest(flexspace_test_sim_plant test_sim_plant.cpp)
  target_compile_definitions(flexspace_test_sim_plant PRIVATE FLEXSPACE_PROJECT_VERSION="${PROJECT_VERSION}")
endif()
# The allocation test replaces the global allocation functions: its own executable.
flexspace_add_gtest(flexspace_test_allocations test_allocations.cpp ${FLEXSPACE_ALLOC_COUNTER})
target_include_directories(flexspace_test_allocations PRIVATE ${PROJECT_SOURCE_DIR}/examples)  # the example's law

if(FLEXSPACE_HAVE_CONTROLLER)
  flexspace_add_gtest(flexspace_test_closed_loop test_determinism.cpp test_config_io.cpp
    test_controller_contract.cpp test_observer_lqr.cpp test_output_feedback.cpp test_stop_request.cpp test_bench.cpp test_safety.cpp test_own_controller.cpp)
  target_compile_definitions(flexspace_test_closed_loop PRIVATE
    FLEXSPACE_EXAMPLES_DIR="${PROJECT_SOURCE_DIR}/examples")
  target_include_directories(flexspace_test_closed_loop PRIVATE ${PROJECT_SOURCE_DIR}/examples)  # the example's law
  # Loads a controller configuration file and prints a summary (used by the Python
  # writer's test, tests/python/test_flight_config.py, through FLEXSPACE_CONFIG_CHECK).
  add_executable(flexspace_config_check flexspace_config_check.cpp)
  target_link_libraries(flexspace_config_check PRIVATE flexspace::core)
  add_test(NAME config_check.example_file
    COMMAND flexspace_config_check ${PROJECT_SOURCE_DIR}/examples/hybrid_rbf_n2.cfg)
  add_test(NAME config_check.flight_file
    COMMAND flexspace_config_check ${PROJECT_SOURCE_DIR}/examples/flight_n2.cfg)
  set_tests_properties(config_check.example_file config_check.flight_file PROPERTIES LABELS cpp)
  # Mutation fuzzer of the controller-file reader (tests/cpp/fuzz_config_io.cpp). ctest runs it
  # for 5 s; .ci/run runs the sanitizer build's copy for 60 s.
  add_executable(flexspace_fuzz_config_io fuzz_config_io.cpp)
  target_link_libraries(flexspace_fuzz_config_io PRIVATE flexspace::core)
  target_include_directories(flexspace_fuzz_config_io PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  add_test(NAME fuzz.config_io_short COMMAND flexspace_fuzz_config_io --seconds 5
    ${PROJECT_SOURCE_DIR}/examples/hybrid_rbf_n2.cfg ${PROJECT_SOURCE_DIR}/examples/flight_n2.cfg)
  set_tests_properties(fuzz.config_io_short PROPERTIES LABELS cpp TIMEOUT 120)
else()
  message(STATUS "flexspace tests: controller sources missing, closed-loop tests not built")
endif()
