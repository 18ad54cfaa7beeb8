# SPDX-License-Identifier: MIT
# The client libraries: libacceld's line reader on its own, libacceld against the real daemon (the
# hardening tests' harness starts acceld --simulate), the examples, and the Python package's pytest suite.
if(NOT TARGET libacceld OR NOT TARGET hardening_harness)
  return()
endif()

# The line reader is internal to the library (not exported): its unit tests compile it in. They need
# no daemon, and run in the arm64 cross build too.
add_executable(libacceld_line_parser_tests line_parser_test.cpp ${PROJECT_SOURCE_DIR}/libacceld/line_parser.c
                                           ${PROJECT_SOURCE_DIR}/libacceld/json_scan.c)
target_include_directories(libacceld_line_parser_tests PRIVATE ${PROJECT_SOURCE_DIR}
                           ${PROJECT_SOURCE_DIR}/libacceld/include)
target_link_libraries(libacceld_line_parser_tests PRIVATE nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_definitions(libacceld_line_parser_tests PRIVATE ACCELD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(libacceld_line_parser_tests DISCOVERY_TIMEOUT 30)

# The library through its public API against the real daemon (label client: the native run only).
# Each case starts its own daemon; they run side by side. libacceld_level_test.cpp: the zero reference,
# steady readings and alarms.
add_executable(libacceld_tests libacceld_test.cpp libacceld_level_test.cpp)
target_link_libraries(libacceld_tests PRIVATE libacceld hardening_harness GTest::gtest_main)
gtest_discover_tests(libacceld_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120 LABELS client)

if(CMAKE_CROSSCOMPILING) # the rest builds and runs host programs against the target's
  return()
endif()

# The exported symbols are the version script's and the Debian symbols file's, each in the header.
add_test(NAME libacceld.exported_symbols
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/exported_symbols_test.sh $<TARGET_FILE:libacceld> ${PROJECT_SOURCE_DIR})

# The Python package's suite, with Debian's python3-pytest (tools/install-deps.sh installs it), one CTest
# entry per module so that they run side by side. Debian's interpreter first: that is where
# python3-pytest is.
find_program(ACCELD_PYTEST_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT ACCELD_PYTEST_PYTHON)
  find_program(ACCELD_PYTEST_PYTHON NAMES python3 REQUIRED)
endif()
execute_process(COMMAND ${ACCELD_PYTEST_PYTHON} -c "import pytest" RESULT_VARIABLE no_pytest OUTPUT_QUIET ERROR_QUIET)
if(no_pytest)
  message(FATAL_ERROR "${ACCELD_PYTEST_PYTHON} has no pytest: apt-get install python3-pytest (tools/install-deps.sh)")
endif()
file(GLOB python_tests CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/python/tests/test_*.py)
foreach(test_file ${python_tests})
  get_filename_component(module ${test_file} NAME_WE)
  add_test(NAME python.${module}
           COMMAND ${ACCELD_PYTEST_PYTHON} -m pytest -q -p no:cacheprovider ${test_file}
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/python)
  set_tests_properties(python.${module} PROPERTIES TIMEOUT 300 LABELS client
                       ENVIRONMENT "ACCELD_BINARY=$<TARGET_FILE:acceld>;ACCELD_VERSION=${PROJECT_VERSION};PYTHONDONTWRITEBYTECODE=1")
endforeach()

# The examples as users build and run them: tilt.c with pkg-config against a staged installation of
# libacceld0 and libacceld-dev, tilt and level against the daemon.
add_test(NAME examples.c_with_pkg_config
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/examples_test.sh ${PROJECT_BINARY_DIR} $<TARGET_FILE:acceld>
                 $<TARGET_FILE:example_tilt> $<TARGET_FILE:example_level> "${ACCELD_SANITIZE}")
set_tests_properties(examples.c_with_pkg_config PROPERTIES TIMEOUT 120 LABELS client)
