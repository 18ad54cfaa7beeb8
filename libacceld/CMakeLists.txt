# SPDX-License-Identifier: MIT
# libacceld: the C client library (libacceld.so.0), its header acceld/acceld.h and acceld.pc. Plain C11
# on the C library alone: no C++ runtime, no exception and no third-party type crosses its ABI, and only
# the acceld_* functions of the version script are exported.
add_library(libacceld SHARED acceld.c calibrate.c json_scan.c level.c line_parser.c)
set_target_properties(libacceld PROPERTIES
  OUTPUT_NAME acceld
  VERSION ${PROJECT_VERSION}
  SOVERSION 0
  C_STANDARD 11
  C_STANDARD_REQUIRED ON
  C_EXTENSIONS OFF
  C_VISIBILITY_PRESET hidden
  LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/libacceld.map)
target_include_directories(libacceld PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_options(libacceld PRIVATE -Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/libacceld.map
                    -Wl,--no-undefined -Wl,-z,relro -Wl,-z,now)
target_compile_options(libacceld PRIVATE -Wstrict-prototypes -Wmissing-prototypes)

configure_file(acceld.pc.in ${CMAKE_CURRENT_BINARY_DIR}/acceld.pc @ONLY)

# libacceld0 holds the shared object; libacceld-dev the header, the link-time symlink and acceld.pc.
install(TARGETS libacceld
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT libacceld0 NAMELINK_COMPONENT libacceld-dev)
install(FILES include/acceld/acceld.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/acceld COMPONENT libacceld-dev)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/acceld.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig
        COMPONENT libacceld-dev)
