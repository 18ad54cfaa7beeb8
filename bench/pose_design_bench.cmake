# SPDX-License-Identifier: MIT
# The adaptive calibration session against the fixed twelve poses (pose_design_bench.cpp): poses needed for
# the same standard errors over 20 simulated sensors. Figures only; nothing is asserted.
if(TARGET acceld_daemon)
  add_executable(pose_design_bench ${CMAKE_CURRENT_LIST_DIR}/pose_design_bench.cpp)
  target_link_libraries(pose_design_bench PRIVATE acceld_daemon acceld_calib acceld_sim)
  add_custom_target(run_pose_design_bench COMMAND pose_design_bench DEPENDS pose_design_bench USES_TERMINAL)
  add_dependencies(bench run_pose_design_bench)
endif()
