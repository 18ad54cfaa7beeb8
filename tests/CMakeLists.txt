# SPDX-License-Identifier: MIT
# One test executable per component; each links only the library it tests (and the simulator
# where it needs a device).
include(GoogleTest)
foreach(suite common driver sim calib daemon hardening mqtt client)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${suite}/CMakeLists.txt)
    add_subdirectory(${suite})
  endif()
endforeach()
