# SPDX-License-Identifier: MIT
# acceld under load (daemon_bench.cpp): CPU per second, resident memory and sample latency at 40 Hz with 1
# and 64 watchers, and losses at 3200 Hz with 16 watchers. Figures only; nothing is asserted.
if(TARGET acceld)
  add_executable(daemon_bench ${CMAKE_CURRENT_LIST_DIR}/daemon_bench.cpp)
  target_link_libraries(daemon_bench PRIVATE acceld_common nlohmann_json::nlohmann_json)
  target_compile_definitions(daemon_bench PRIVATE ACCELD_BINARY="$<TARGET_FILE:acceld>")
  add_dependencies(daemon_bench acceld)
  add_custom_target(run_daemon_bench COMMAND daemon_bench DEPENDS daemon_bench USES_TERMINAL)
  add_dependencies(bench run_daemon_bench)
endif()
