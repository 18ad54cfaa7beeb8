# SPDX-License-Identifier: MIT
# The simulated ADXL345 and its physics.
add_executable(sim_tests
  physics_test.cpp
  simulated_adxl345_test.cpp)
target_link_libraries(sim_tests PRIVATE acceld_sim GTest::gtest_main)
gtest_discover_tests(sim_tests TEST_PREFIX "sim.")
