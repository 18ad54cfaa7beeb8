# SPDX-License-Identifier: MIT
# acceld_driver: the ADXL345 over /dev/i2c-N, its interrupt pin through libgpiod (or a timerfd), and
# the sampler state machine that turns the device's FIFO into output samples; and an accelerometer a
# kernel driver owns, through its IIO device (sysfs, buffer), with its own sampler.
add_library(acceld_driver STATIC
  adxl345.cpp
  block_averager.cpp
  gpio_interrupt.cpp
  i2c_dev_bus.cpp
  i2c_device.cpp
  iio_buffer.cpp
  iio_device.cpp
  iio_rate_plan.cpp
  iio_sampler.cpp
  rate_plan.cpp
  sampler.cpp
  syscall_interface.cpp
  timer_pacer.cpp
  wait_set.cpp)
target_include_directories(acceld_driver PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(acceld_driver PUBLIC acceld_common PkgConfig::GPIOD Threads::Threads)
