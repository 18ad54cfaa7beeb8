# SPDX-License-Identifier: MIT
# imu_tk's accelerometer calibration of its own Xsens file: the reference that fit_reference_bench times
# `accelctl fit` against (docs/PERFORMANCE.md). Standalone, not part of the project's build: it needs a
# checkout of imu_tk (network) and Ceres (Debian 12: libceres-dev). imu_tk's own CMakeLists also builds its
# Qt/VTK viewers; only its calibration library is compiled here.
#   cmake -S bench/imu_tk_reference -B /tmp/imu_tk_build -DIMU_TK_SOURCE=/path/to/imu_tk
#   cmake --build /tmp/imu_tk_build -j2
cmake_minimum_required(VERSION 3.16)
project(imu_tk_reference CXX)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(IMU_TK_SOURCE "" CACHE PATH "a checkout of github.com/Kyle-ak/imu_tk")
if(NOT EXISTS "${IMU_TK_SOURCE}/src/calibration.cpp")
  message(FATAL_ERROR "IMU_TK_SOURCE must name a checkout of imu_tk (src/calibration.cpp not found)")
endif()
find_package(Ceres REQUIRED)
add_library(imu_tk STATIC ${IMU_TK_SOURCE}/src/calibration.cpp ${IMU_TK_SOURCE}/src/filters.cpp
                          ${IMU_TK_SOURCE}/src/io_utils.cpp)
target_include_directories(imu_tk PUBLIC ${IMU_TK_SOURCE}/include)
target_link_libraries(imu_tk PUBLIC Ceres::ceres)
add_executable(xsens_acc_calib xsens_acc_calib.cpp)
target_link_libraries(xsens_acc_calib imu_tk)
