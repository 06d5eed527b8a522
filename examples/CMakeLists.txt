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

# A controller of your own (pd_feedforward.hpp) on the test bench: ClosedLoop::run(law), run_batch.
add_executable(own_controller own_controller.cpp)
target_link_libraries(own_controller PRIVATE flexspace::core)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(own_controller PRIVATE -Wall -Wextra)
endif()

if(FLEXSPACE_BUILD_TESTS)
  # The whole 8 s trajectory on the bench; the status line says how the law did (not a tuned design).
  add_test(NAME example.own_controller COMMAND own_controller)
  set_tests_properties(example.own_controller PROPERTIES LABELS example TIMEOUT 120
    PASS_REGULAR_EXPRESSION "own_controller: status=[a-z_]+ wn=20 .*samples=8001 .*\nown_controller: batch wn=10 status=completed")
  add_test(NAME example.own_controller_short_unverified COMMAND own_controller --duration 0.5)
  set_tests_properties(example.own_controller_short_unverified PROPERTIES LABELS example TIMEOUT 60
    PASS_REGULAR_EXPRESSION "own_controller: status=unverified")
  # A short paced run of the shipped flight configuration, as a smoke test (CI also runs the
  # whole 8 s trajectory unpaced and checks the late tracking error: see .ci/run).
  # It ends before the late window, so the control is not verified: status unverified, not ok.
  add_test(NAME example.flight_loop
    COMMAND flight_loop --duration 0.3 --config ${CMAKE_CURRENT_SOURCE_DIR}/flight_n2.cfg)
  set_tests_properties(example.flight_loop PROPERTIES LABELS example TIMEOUT 30
    PASS_REGULAR_EXPRESSION "flight_loop: status=unverified: the run ends at 0.3 s")
  # Statuses with the Python meaning: the default 2 s and a one-step run verify nothing; limits
  # are checked (the paper's hybrid + RBF file at 1 kHz commands 1.7e3 N m within 2 s); absurd
  # durations are refused.
  add_test(NAME example.flight_loop_default_duration_unverified
    COMMAND flight_loop --no-sleep --config ${CMAKE_CURRENT_SOURCE_DIR}/flight_n2.cfg)
  add_test(NAME example.flight_loop_hybrid_not_ok
    COMMAND flight_loop --no-sleep --config ${CMAKE_CURRENT_SOURCE_DIR}/hybrid_rbf_n2.cfg)
  set_tests_properties(example.flight_loop_hybrid_not_ok PROPERTIES LABELS example TIMEOUT 60
    PASS_REGULAR_EXPRESSION "flight_loop: status=torque_absurd")
  add_test(NAME example.flight_loop_one_step_unverified
    COMMAND flight_loop --no-sleep --duration 0.001 --config ${CMAKE_CURRENT_SOURCE_DIR}/flight_n2.cfg)
  set_tests_properties(example.flight_loop_default_duration_unverified example.flight_loop_one_step_unverified
    PROPERTIES LABELS example TIMEOUT 60 PASS_REGULAR_EXPRESSION "flight_loop: status=unverified")
  add_test(NAME example.flight_loop_torque_limit
    COMMAND flight_loop --no-sleep --duration 8 --max-torque 5 --config ${CMAKE_CURRENT_SOURCE_DIR}/flight_n2.cfg)
  set_tests_properties(example.flight_loop_torque_limit PROPERTIES LABELS example TIMEOUT 120
    PASS_REGULAR_EXPRESSION "flight_loop: status=torque_absurd: peak")
  add_test(NAME example.flight_loop_absurd_duration
    COMMAND flight_loop --no-sleep --duration 1e300 --config ${CMAKE_CURRENT_SOURCE_DIR}/flight_n2.cfg)
  set_tests_properties(example.flight_loop_absurd_duration PROPERTIES LABELS example TIMEOUT 30
    PASS_REGULAR_EXPRESSION "steps: more than")
endif()
