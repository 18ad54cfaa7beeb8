# SPDX-License-Identifier: MIT
# Tilt after six hand-placed faces, auto against six-position, over many seeded recordings
# (six_face_tilt_bench.cpp). Figures only; nothing is asserted.
add_executable(six_face_tilt_bench ${CMAKE_CURRENT_LIST_DIR}/six_face_tilt_bench.cpp)
target_link_libraries(six_face_tilt_bench PRIVATE acceld_calib acceld_sim)
target_include_directories(six_face_tilt_bench PRIVATE ${PROJECT_SOURCE_DIR})
add_custom_target(run_six_face_tilt_bench COMMAND six_face_tilt_bench DEPENDS six_face_tilt_bench USES_TERMINAL)
add_dependencies(bench run_six_face_tilt_bench)
