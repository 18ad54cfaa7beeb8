# SPDX-License-Identifier: MIT
# End-to-end daemon figures that daemon_bench.cmake lacks (3200 Hz with 1 and 64 watchers, 40 Hz among
# 256 clients): the real acceld on the simulated sensor, measured from outside (CPU and
# RSS from /proc, latency from each sample's timestamp to its receipt by a client). Needs the
# hardening tests' harness, so it is built with the tests.
if(TARGET hardening_harness)
  add_executable(e2e_daemon_bench ${CMAKE_CURRENT_LIST_DIR}/e2e_daemon_bench.cpp)
  target_link_libraries(e2e_daemon_bench PRIVATE hardening_harness)
  add_custom_target(run_e2e_daemon_bench COMMAND e2e_daemon_bench DEPENDS e2e_daemon_bench USES_TERMINAL)
  add_dependencies(bench run_e2e_daemon_bench)
endif()
