# SPDX-License-Identifier: MIT
# The examples users copy. Built here against the in-tree libacceld (so that they keep compiling,
# warning-free); the tests run them against the daemon, and build tilt.c the way a user does, with
# pkg-config on an installed copy. Installed as documentation in libacceld-dev and python3-acceld.
add_executable(example_tilt tilt.c)
add_executable(example_level level.c)
foreach(example example_tilt example_level)
  target_link_libraries(${example} PRIVATE libacceld)
  set_target_properties(${example} PROPERTIES C_STANDARD 11 C_EXTENSIONS OFF)
endforeach()
target_link_libraries(example_level PRIVATE m)

install(FILES tilt.c level.c DESTINATION ${CMAKE_INSTALL_DATAROOTDIR}/doc/libacceld-dev/examples
        COMPONENT libacceld-dev)
install(FILES tilt.py tilt_logger.py DESTINATION ${CMAKE_INSTALL_DATAROOTDIR}/doc/python3-acceld/examples
        COMPONENT python3-acceld)
