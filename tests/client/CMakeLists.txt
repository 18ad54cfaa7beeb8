# SPDX-License-Identifier: MIT
# The client library: libacceld's line reader on its own, and libacceld against the real daemon (the
# hardening tests' harness starts acceld --simulate).
if(NOT TARGET libacceld OR NOT TARGET hardening_harness)
  return()
endif()

# The line reader is internal to the library (not exported): its unit tests compile it in. They need
# no daemon, and run in the arm64 cross build too.
add_executable(libacceld_line_parser_tests line_parser_test.cpp ${PROJECT_SOURCE_DIR}/libacceld/line_parser.c)
target_include_directories(libacceld_line_parser_tests PRIVATE ${PROJECT_SOURCE_DIR}
                           ${PROJECT_SOURCE_DIR}/libacceld/include)
target_link_libraries(libacceld_line_parser_tests PRIVATE nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_definitions(libacceld_line_parser_tests PRIVATE ACCELD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(libacceld_line_parser_tests DISCOVERY_TIMEOUT 30)

# The library through its public API against the real daemon (label client: the native run only).
# Each case starts its own daemon; they run side by side.
add_executable(libacceld_tests libacceld_test.cpp)
target_link_libraries(libacceld_tests PRIVATE libacceld hardening_harness GTest::gtest_main)
gtest_discover_tests(libacceld_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120 LABELS client)
