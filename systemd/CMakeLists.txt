# SPDX-License-Identifier: MIT
# Install rules: the programs, the systemd units, the sysusers.d and udev files, the configuration
# (a conffile in the package) and the guides the manual pages name; plus the CTest that checks the units.

# Debian's systemd.pc names /lib/systemd/system; that is only right when installing into /usr.
find_package(PkgConfig REQUIRED)
pkg_get_variable(ACCELD_PKGCONFIG_UNITDIR systemd systemdsystemunitdir)
if(ACCELD_PKGCONFIG_UNITDIR AND CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  set(default_unitdir ${ACCELD_PKGCONFIG_UNITDIR})
else()
  set(default_unitdir ${CMAKE_INSTALL_PREFIX}/lib/systemd/system)
endif()
# The default follows CMAKE_INSTALL_PREFIX when it changes (the package is built from a tree first
# configured for /usr/local), unless the directory was set by hand.
if(NOT DEFINED ACCELD_SYSTEMD_UNITDIR OR ACCELD_SYSTEMD_UNITDIR STREQUAL ACCELD_SYSTEMD_UNITDIR_DEFAULT)
  set(ACCELD_SYSTEMD_UNITDIR ${default_unitdir} CACHE PATH "Where the systemd units are installed" FORCE)
endif()
set(ACCELD_SYSTEMD_UNITDIR_DEFAULT ${default_unitdir} CACHE INTERNAL "")

set(ACCELD_BINDIR ${CMAKE_INSTALL_FULL_BINDIR})
set(ACCELD_CONFDIR ${CMAKE_INSTALL_FULL_SYSCONFDIR}/acceld)
set(ACCELD_DOCDIR ${CMAKE_INSTALL_FULL_DATAROOTDIR}/doc/acceld)
configure_file(acceld.service.in ${CMAKE_CURRENT_BINARY_DIR}/acceld.service @ONLY)
configure_file(acceld.socket.in ${CMAKE_CURRENT_BINARY_DIR}/acceld.socket @ONLY)
configure_file(acceld-mqtt.service.in ${CMAKE_CURRENT_BINARY_DIR}/acceld-mqtt.service @ONLY)

foreach(program acceld accelctl acceld-mqtt)
  if(TARGET ${program})
    install(TARGETS ${program} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endif()
endforeach()

install(FILES ${CMAKE_CURRENT_BINARY_DIR}/acceld.service ${CMAKE_CURRENT_BINARY_DIR}/acceld.socket
        DESTINATION ${ACCELD_SYSTEMD_UNITDIR})
# acceld-mqtt's unit is installed, not enabled; its settings are an example until copied to
# /etc/acceld/mqtt.toml (the unit's ConditionPathExists=), so a fresh install publishes nothing.
if(TARGET acceld-mqtt)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/acceld-mqtt.service DESTINATION ${ACCELD_SYSTEMD_UNITDIR})
  install(FILES ${PROJECT_SOURCE_DIR}/config/mqtt.toml DESTINATION ${CMAKE_INSTALL_DATAROOTDIR}/doc/acceld/examples)
  if(EXISTS ${PROJECT_SOURCE_DIR}/docs/MQTT.md)
    install(FILES ${PROJECT_SOURCE_DIR}/docs/MQTT.md DESTINATION ${CMAKE_INSTALL_DATAROOTDIR}/doc/acceld)
  endif()
endif()
install(FILES acceld.sysusers DESTINATION lib/sysusers.d RENAME acceld.conf)
install(FILES 60-acceld.rules DESTINATION lib/udev/rules.d)
if(EXISTS ${PROJECT_SOURCE_DIR}/config/acceld.toml)
  install(FILES ${PROJECT_SOURCE_DIR}/config/acceld.toml DESTINATION ${ACCELD_CONFDIR})
endif()
# The guides the manual pages point to.
foreach(guide RASPBERRY_PI.md PROTOCOL.md IIO.md)
  if(EXISTS ${PROJECT_SOURCE_DIR}/docs/${guide})
    install(FILES ${PROJECT_SOURCE_DIR}/docs/${guide} DESTINATION ${CMAKE_INSTALL_DATAROOTDIR}/doc/acceld)
  endif()
endforeach()

# systemd-analyze verify and security on the configured units (tests/systemd/check-units.sh).
find_program(SYSTEMD_ANALYZE systemd-analyze)
if(ACCELD_BUILD_TESTS AND SYSTEMD_ANALYZE)
  enable_testing()
  # The daemon's target may be defined after this folder, so decide when generating.
  add_test(NAME systemd_units_check
           COMMAND ${PROJECT_SOURCE_DIR}/tests/systemd/check-units.sh ${CMAKE_CURRENT_BINARY_DIR}
                   ${CMAKE_CURRENT_SOURCE_DIR}/acceld.sysusers
                   "$<$<TARGET_EXISTS:acceld>:$<TARGET_FILE:acceld>>")
  set_tests_properties(systemd_units_check PROPERTIES SKIP_RETURN_CODE 77 LABELS systemd)
endif()
