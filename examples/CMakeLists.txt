# C++ examples (FLEXSPACE_BUILD_EXAMPLES=ON).
if(NOT FLEXSPACE_HAVE_CONTROLLER)
  message(STATUS "flexspace examples: controller sources missing, flight_loop not built")
  return()
endif()

add_executable(flight_loop flight_loop.cpp)
target_link_libraries(flight_loop PRIVATE flexspace::core)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(flight_loop PRIVATE -Wall -Wextra)
endif()

if(FLEXSPACE_BUILD_TESTS)
  # A short paced run of the shipped flight configuration, as a smoke test (CI also runs the
  # whole 8 s trajectory unpaced and checks the late tracking error: see .ci/run).
  add_test(NAME example.flight_loop
    COMMAND flight_loop --duration 0.3 --config ${CMAKE_CURRENT_SOURCE_DIR}/flight_n2.cfg)
  set_tests_properties(example.flight_loop PROPERTIES LABELS example TIMEOUT 30
    PASS_REGULAR_EXPRESSION "flight_loop: status=ok")
endif()
