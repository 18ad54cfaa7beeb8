# SPDX-License-Identifier: MIT
# acceld_sim: the simulated ADXL345 (register model behind driver::I2cBus) and its physics (motions, the
# paper's error model, recording, scenarios). It uses only the driver's interface headers.
# Tilt comes from calib (calib/reading.h), the one formula.
add_library(acceld_sim STATIC
  physics.cpp
  simulated_adxl345.cpp)
target_include_directories(acceld_sim PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(acceld_sim PUBLIC acceld_common acceld_calib Eigen3::Eigen Threads::Threads)
if(TARGET acceld_driver)
  target_link_libraries(acceld_sim PUBLIC acceld_driver)
endif()
