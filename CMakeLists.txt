# SPDX-License-Identifier: MIT
cmake_minimum_required(VERSION 3.25)
project(acceld VERSION 0.2.0 DESCRIPTION "Calibrated tilt from an ADXL345 accelerometer" LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
# RelWithDebInfo carries line tables only (-g1): enough for backtraces, sanitizer reports and perf. Full -g
# (every local's location in every Eigen and JSON template) costs half as much compile time again, and the
# packages are stripped anyway.
include(cmake/line_tables.cmake)

option(ACCELD_WERROR "Treat compiler warnings as errors" OFF)
option(ACCELD_BUILD_TESTS "Build the GoogleTest suites" ON)
option(ACCELD_BUILD_BENCHMARKS "Build the benchmarks" ON)
set(ACCELD_SANITIZE "" CACHE STRING "Sanitizers to build with: 'address,undefined' or 'thread'")

include(GNUInstallDirs)
# Install rules without a component belong to the acceld package; the client libraries name theirs
# (libacceld0, libacceld-dev, python3-acceld: cmake/packaging.cmake).
set(CMAKE_INSTALL_DEFAULT_COMPONENT_NAME acceld)

add_compile_options(-Wall -Wextra -Wpedantic -Wshadow -Wcast-align -Wnull-dereference -Wformat=2
                    "$<$<COMPILE_LANGUAGE:CXX>:-Wnon-virtual-dtor;-Wold-style-cast;-Woverloaded-virtual>")
if(ACCELD_WERROR)
  add_compile_options(-Werror)
endif()
if(ACCELD_SANITIZE)
  add_compile_options(-fsanitize=${ACCELD_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${ACCELD_SANITIZE})
endif()

find_package(PkgConfig REQUIRED)
pkg_check_modules(GPIOD REQUIRED IMPORTED_TARGET libgpiodcxx>=1.6)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(tomlplusplus 3 REQUIRED)
find_package(CLI11 2 REQUIRED)
find_package(Threads REQUIRED)

# One library target per folder; the repository root is the include root ("driver/adxl345.h").
# libacceld (C) and python (the acceld package) are the client libraries other programs use.
foreach(component common driver sim calib protocol daemon mqtt cli libacceld python examples)
  add_subdirectory(${component})
endforeach()

# Install rules, systemd units, manual pages and the Debian package.
if(EXISTS ${PROJECT_SOURCE_DIR}/systemd/CMakeLists.txt)
  add_subdirectory(systemd)
endif()
if(EXISTS ${PROJECT_SOURCE_DIR}/docs/man/CMakeLists.txt)
  add_subdirectory(docs/man)
endif()
if(EXISTS ${PROJECT_SOURCE_DIR}/cmake/packaging.cmake)
  include(cmake/packaging.cmake)
endif()

if(ACCELD_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(ACCELD_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
