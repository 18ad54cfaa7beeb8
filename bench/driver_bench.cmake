# SPDX-License-Identifier: MIT
# Driver benchmarks: the ring buffer's push and read, and the sampler's cost per device sample on
# the simulated ADXL345. Figures only; nothing is asserted.
add_executable(ring_buffer_bench ${CMAKE_CURRENT_LIST_DIR}/ring_buffer_bench.cpp)
target_link_libraries(ring_buffer_bench PRIVATE acceld_driver acceld_sim benchmark::benchmark Threads::Threads)
add_custom_target(run_ring_buffer_bench COMMAND ring_buffer_bench DEPENDS ring_buffer_bench USES_TERMINAL)
add_dependencies(bench run_ring_buffer_bench)
