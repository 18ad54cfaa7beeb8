# SPDX-License-Identifier: MIT
# libFuzzer harnesses for acceld's parsers of untrusted text: a standalone project built with clang
#   cmake -S fuzz -B build-fuzz -DCMAKE_CXX_COMPILER=clang++
# It compiles the parsers' own sources with coverage and ASan/UBSan; tools/fuzz.sh builds and runs it.
#   (the C of libacceld too: -DCMAKE_C_COMPILER=clang)
cmake_minimum_required(VERSION 3.25)
project(acceld_fuzz LANGUAGES C CXX)

if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang" OR NOT CMAKE_C_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "libFuzzer needs clang: configure with -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++")
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
include(${PROJECT_SOURCE_DIR}/../cmake/line_tables.cmake)

get_filename_component(ACCELD_ROOT ${PROJECT_SOURCE_DIR}/.. ABSOLUTE)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
# toml++ is used header-only (its default) instead of Debian's shared library, so that the TOML parser
# itself is instrumented and its branches count as coverage.
find_path(TOMLPLUSPLUS_INCLUDE_DIR toml++/toml.h REQUIRED)

set(ACCELD_FUZZ_SANITIZERS "address,undefined" CACHE STRING "Sanitizers linked into the fuzzers")
add_compile_options(-Wall -Wextra -fno-omit-frame-pointer -fno-sanitize-recover=all
                    -fsanitize=fuzzer-no-link,${ACCELD_FUZZ_SANITIZERS})

# The code under test, exactly as the daemon and the calibration library compile it: the parsers, the
# calibration library they call (method names, coefficient bounds) and common's file reading.
add_library(fuzz_common STATIC ${ACCELD_ROOT}/common/regular_file.cpp)
target_include_directories(fuzz_common PUBLIC ${ACCELD_ROOT})

file(GLOB fuzz_calib_sources ${ACCELD_ROOT}/calib/*.cpp)
add_library(fuzz_calib_parsers STATIC ${fuzz_calib_sources})
target_include_directories(fuzz_calib_parsers PUBLIC ${ACCELD_ROOT})
target_link_libraries(fuzz_calib_parsers PUBLIC fuzz_common Eigen3::Eigen nlohmann_json::nlohmann_json)
target_compile_options(fuzz_calib_parsers PRIVATE -fno-math-errno)

add_library(fuzz_daemon_parsers STATIC ${ACCELD_ROOT}/protocol/protocol.cpp ${ACCELD_ROOT}/daemon/config.cpp)
target_include_directories(fuzz_daemon_parsers PUBLIC ${ACCELD_ROOT} ${TOMLPLUSPLUS_INCLUDE_DIR})
target_compile_definitions(fuzz_daemon_parsers PUBLIC ACCELD_VERSION="fuzz")
target_link_libraries(fuzz_daemon_parsers PUBLIC fuzz_calib_parsers fuzz_common Eigen3::Eigen
                      nlohmann_json::nlohmann_json)

# libacceld's reader of the daemon's lines, the C the library compiles.
add_library(fuzz_client_parser STATIC ${ACCELD_ROOT}/libacceld/line_parser.c ${ACCELD_ROOT}/libacceld/json_scan.c)
target_include_directories(fuzz_client_parser PUBLIC ${ACCELD_ROOT} ${ACCELD_ROOT}/libacceld/include)
set_target_properties(fuzz_client_parser PROPERTIES C_STANDARD 11 C_EXTENSIONS OFF)

function(acceld_fuzzer name library)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${library})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,${ACCELD_FUZZ_SANITIZERS})
endfunction()

acceld_fuzzer(fuzz_request fuzz_daemon_parsers)
acceld_fuzzer(fuzz_config fuzz_daemon_parsers)
acceld_fuzzer(fuzz_mount_matrix fuzz_daemon_parsers)
acceld_fuzzer(fuzz_coefficients fuzz_calib_parsers)
acceld_fuzzer(fuzz_recording fuzz_calib_parsers)
acceld_fuzzer(fuzz_client_line fuzz_client_parser)
target_link_libraries(fuzz_client_line PRIVATE nlohmann_json::nlohmann_json)
