# SPDX-License-Identifier: MIT
# driver_tests: the driver against the simulated ADXL345, the i2c-dev layer against a recording
# syscall interface, and the IIO layer on a fake sysfs tree. probe_command_tests: end-to-end runs of the accelctl binary.
add_executable(driver_tests
  adxl345_test.cpp
  gpio_interrupt_test.cpp
  i2c_dev_bus_test.cpp
  i2c_device_test.cpp
  iio_device_test.cpp
  iio_sampler_test.cpp
  rate_plan_test.cpp
  ring_buffer_test.cpp
  sampler_test.cpp)
target_link_libraries(driver_tests PRIVATE acceld_driver acceld_sim GTest::gtest GTest::gtest_main
                      Threads::Threads)
gtest_discover_tests(driver_tests DISCOVERY_TIMEOUT 60)

# `accelctl probe` run as a user would: needs the accelctl executable from daemon/.
if(TARGET accelctl)
  add_executable(probe_command_tests probe_command_test.cpp)
  target_link_libraries(probe_command_tests PRIVATE nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main)
  target_compile_definitions(probe_command_tests PRIVATE ACCELCTL_PATH="$<TARGET_FILE:accelctl>")
  add_dependencies(probe_command_tests accelctl)
  gtest_discover_tests(probe_command_tests DISCOVERY_TIMEOUT 60)
endif()
