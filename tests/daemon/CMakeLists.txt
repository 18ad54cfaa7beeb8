# SPDX-License-Identifier: MIT
# daemon_tests: unit tests of the daemon's pieces, and end-to-end tests that start the real acceld (and
# accelctl) on a temporary socket and state directory with the simulated sensor.
add_executable(daemon_tests
  calibration_replies_test.cpp
  calibration_session_test.cpp
  calibration_store_test.cpp
  config_test.cpp
  end_to_end_test.cpp
  health_test.cpp
  iio_backend_test.cpp
  iio_end_to_end_test.cpp
  level_end_to_end_test.cpp
  level_test.cpp
  native_watch_test.cpp
  noise_command_test.cpp
  protocol_test.cpp
  sensor_runtime_test.cpp
  test_daemon.cpp
  tilt_alarms_test.cpp)
target_link_libraries(daemon_tests PRIVATE acceld_daemon GTest::gtest_main)
target_compile_definitions(daemon_tests PRIVATE
  ACCELD_BINARY="$<TARGET_FILE:acceld>"
  ACCELCTL_BINARY="$<TARGET_FILE:accelctl>"
  DAEMON_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
  ACCELD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(daemon_tests acceld accelctl)
# The end-to-end tests each start their own daemon; they may run in parallel.
gtest_discover_tests(daemon_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120)
