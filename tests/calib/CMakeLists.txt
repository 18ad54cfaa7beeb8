# SPDX-License-Identifier: MIT
# The calibration engine. The simulator's physics makes the acceptance recordings; the library itself
# never links it.
add_executable(calib_tests
  recording_test.cpp
  static_detector_test.cpp
  six_position_test.cpp
  pso_test.cpp
  calibrator_test.cpp
  coefficients_file_test.cpp
  svg_report_test.cpp
  acceptance_test.cpp
  six_pose_acceptance_test.cpp
  allan_deviation_test.cpp
  calibration_health_test.cpp
  noise_report_test.cpp
  reading_test.cpp
  steady_reading_test.cpp
  tilt_reference_test.cpp
  pose_design_test.cpp
  tilt_alarm_test.cpp
  least_squares_test.cpp
  physical_errors_test.cpp
  noise_free_test.cpp)
target_link_libraries(calib_tests PRIVATE acceld_calib acceld_sim GTest::gtest_main)
target_compile_definitions(calib_tests PRIVATE ACCELD_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
gtest_discover_tests(calib_tests TEST_PREFIX "calib." DISCOVERY_TIMEOUT 60)
