# SPDX-License-Identifier: MIT
# The acceld Python package (python/src/acceld): installed for the Debian package python3-acceld from
# the same files and metadata as its wheel (backend/acceld_build.py), and tested with pytest
# against the real daemon. Nothing to compile.
find_package(Python3 3.11 REQUIRED COMPONENTS Interpreter)

# pyproject.toml's version is the project's: a release bumps both.
file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/pyproject.toml acceld_py_version REGEX "^version = ")
if(NOT acceld_py_version STREQUAL "version = \"${PROJECT_VERSION}\"")
  message(FATAL_ERROR "python/pyproject.toml has ${acceld_py_version}: it must be ${PROJECT_VERSION} "
                      "(project() in CMakeLists.txt)")
endif()

set(ACCELD_PYTHON_DIR lib/python3/dist-packages CACHE STRING
    "Where the acceld Python package is installed, under the prefix (Debian's dist-packages)")
install(CODE "
  set(target \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/${ACCELD_PYTHON_DIR}\")
  message(STATUS \"Installing the acceld Python package into \${target}\")
  execute_process(COMMAND \"${Python3_EXECUTABLE}\" \"${CMAKE_CURRENT_SOURCE_DIR}/backend/acceld_build.py\"
                          install \"\${target}\" RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR \"installing the acceld Python package failed\")
  endif()" COMPONENT python3-acceld)
