# SPDX-License-Identifier: MIT
# The client libraries' figures: libacceld's cost per streamed sample (client_line_bench: the line reader,
# nlohmann-json beside it, the whole acceld_next path over a socket), and libacceld and the Python package
# watching the real daemon at its highest output rate, each beside the daemon's own CPU
# (client_watch_bench; needs the hardening tests' harness). Figures only; nothing is asserted.
if(TARGET libacceld)
  add_executable(client_line_bench ${CMAKE_CURRENT_LIST_DIR}/client_line_bench.cpp
                 ${PROJECT_SOURCE_DIR}/libacceld/line_parser.c ${PROJECT_SOURCE_DIR}/libacceld/json_scan.c)
  target_include_directories(client_line_bench PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(client_line_bench PRIVATE libacceld nlohmann_json::nlohmann_json benchmark::benchmark
                        Threads::Threads)
  add_custom_target(run_client_line_bench COMMAND client_line_bench DEPENDS client_line_bench USES_TERMINAL)
  add_dependencies(bench run_client_line_bench)
endif()
if(TARGET libacceld AND TARGET hardening_harness)
  add_executable(client_watch_bench ${CMAKE_CURRENT_LIST_DIR}/client_watch_bench.cpp)
  target_link_libraries(client_watch_bench PRIVATE libacceld hardening_harness)
  target_compile_definitions(client_watch_bench PRIVATE ACCELD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_custom_target(run_client_watch_bench COMMAND client_watch_bench DEPENDS client_watch_bench USES_TERMINAL)
  add_dependencies(bench run_client_watch_bench)
endif()
