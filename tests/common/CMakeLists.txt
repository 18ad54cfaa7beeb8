# SPDX-License-Identifier: MIT
# The shared vocabulary: opening user-named files.
add_executable(common_tests regular_file_test.cpp)
target_link_libraries(common_tests PRIVATE acceld_common GTest::gtest_main)
gtest_discover_tests(common_tests TEST_PREFIX "common." DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 60)
