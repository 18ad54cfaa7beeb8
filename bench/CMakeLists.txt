# SPDX-License-Identifier: MIT
# Benchmarks print figures; nothing here is a test. `cmake --build build --target bench` runs them all.
add_custom_target(bench)
foreach(part driver calib daemon e2e mqtt pose_design six_face_tilt client)
  include(${CMAKE_CURRENT_SOURCE_DIR}/${part}_bench.cmake)
endforeach()
