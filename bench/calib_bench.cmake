# SPDX-License-Identifier: MIT
# Calibration benchmarks: PSO on 2,000 samples, the whole fit of xsens_acc.mat (parsing included),
# static detection, the whole `accelctl fit` command as a process (alone, and beside a reference
# program), and the fit's time against the number of still samples. Figures only; nothing is asserted.
add_executable(calib_bench ${CMAKE_CURRENT_LIST_DIR}/calib_bench.cpp)
target_link_libraries(calib_bench PRIVATE acceld_calib acceld_sim benchmark::benchmark)
target_compile_definitions(calib_bench PRIVATE ACCELD_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
add_custom_target(run_calib_bench COMMAND calib_bench DEPENDS calib_bench USES_TERMINAL)
add_dependencies(bench run_calib_bench)
if(TARGET accelctl)
  add_executable(fit_command_bench ${CMAKE_CURRENT_LIST_DIR}/fit_command_bench.cpp)
  target_link_libraries(fit_command_bench PRIVATE benchmark::benchmark)
  add_dependencies(fit_command_bench accelctl)
  target_compile_definitions(fit_command_bench PRIVATE ACCELD_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data"
                             ACCELD_ACCELCTL_PATH="$<TARGET_FILE:accelctl>")
  add_custom_target(run_fit_command_bench COMMAND fit_command_bench DEPENDS fit_command_bench USES_TERMINAL)
  add_dependencies(bench run_fit_command_bench)
  # Side by side with another calibration program given after "--" (docs/PERFORMANCE.md: imu_tk's).
  add_executable(fit_reference_bench ${CMAKE_CURRENT_LIST_DIR}/fit_reference_bench.cpp)
  add_dependencies(fit_reference_bench accelctl)
  target_compile_definitions(fit_reference_bench PRIVATE ACCELD_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data"
                             ACCELD_ACCELCTL_PATH="$<TARGET_FILE:accelctl>")
endif()
# The fit's time against the number of still samples (10k, 100k, 1M).
add_executable(fit_scaling_bench ${CMAKE_CURRENT_LIST_DIR}/fit_scaling_bench.cpp)
target_link_libraries(fit_scaling_bench PRIVATE acceld_calib acceld_sim)
add_custom_target(run_fit_scaling_bench COMMAND fit_scaling_bench DEPENDS fit_scaling_bench USES_TERMINAL)
add_dependencies(bench run_fit_scaling_bench)
