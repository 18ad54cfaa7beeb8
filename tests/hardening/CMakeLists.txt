# SPDX-License-Identifier: MIT
# End-to-end hardening tests: the real acceld process on the simulated sensor and its real socket.
# Faults, persistence under crashes, load and access control. Long cases carry the label "long";
# `ctest -L hardening -LE long` runs the quick ones.
if(NOT TARGET acceld OR NOT TARGET accelctl OR NOT TARGET acceld_calib)
  return()
endif()

add_executable(calibration_save_loop calibration_save_loop.cpp)
target_link_libraries(calibration_save_loop PRIVATE acceld_calib)

add_library(hardening_harness STATIC daemon_harness.cpp)
target_link_libraries(hardening_harness PUBLIC nlohmann_json::nlohmann_json)
target_include_directories(hardening_harness PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(hardening_harness PRIVATE ACCELD_PATH="$<TARGET_FILE:acceld>")
add_dependencies(hardening_harness acceld)

# The arm64 cross build runs no hardening test (under qemu-user their timing means nothing), so it
# need not compile them; the harness stays, for the other suites that start a daemon.
option(ACCELD_BUILD_HARDENING_TESTS "Build the hardening test programs" ON)
if(NOT ACCELD_BUILD_HARDENING_TESTS)
  return()
endif()

set(hardening_tests persistence_test access_control_test load_test load_minute_test fault_test accelctl_test)
foreach(test ${hardening_tests})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${test}.cpp)
    add_executable(hardening_${test} ${test}.cpp)
    target_link_libraries(hardening_${test} PRIVATE hardening_harness acceld_calib GTest::gtest
                          GTest::gtest_main Threads::Threads)
    target_compile_definitions(hardening_${test} PRIVATE SAVE_LOOP_PATH="$<TARGET_FILE:calibration_save_loop>"
                               ACCELCTL_PATH="$<TARGET_FILE:accelctl>")
    add_dependencies(hardening_${test} calibration_save_loop accelctl)
    if(test MATCHES "minute")
      # One case of a minute: a single CTest entry, labelled "long" so that -LE long leaves it out.
      add_test(NAME hardening.${test} COMMAND hardening_${test})
      set_tests_properties(hardening.${test} PROPERTIES LABELS "hardening;long" TIMEOUT 240)
    else()
      gtest_discover_tests(hardening_${test} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS hardening TIMEOUT 240)
    endif()
  endif()
endforeach()
