# SPDX-License-Identifier: MIT
# acceld_cli and accelctl: the command-line client (read, watch, status, calibrate, calibration) over
# the protocol library, and the offline tools: fit (the calibration library on a recording), noise (the
# calibration library's noise figures), probe (the driver on /dev/i2c-N) and fleet (the MQTT view).
# Never the daemon's library, never libsystemd.
add_library(acceld_cli STATIC
  alarm_text.cpp
  client_commands.cpp
  daemon_wait.cpp
  level_command.cpp
  exit_codes.cpp
  fit_command.cpp
  noise_command.cpp
  option_checks.cpp
  probe_command.cpp)
target_link_libraries(acceld_cli PUBLIC acceld_protocol acceld_calib acceld_driver acceld_sim acceld_common
                      CLI11::CLI11 nlohmann_json::nlohmann_json)
add_executable(accelctl accelctl_main.cpp)
target_link_libraries(accelctl PRIVATE acceld_cli)
# `accelctl fleet` is the MQTT bridge's view of every board (mqtt/fleet_command.h), in a program of its
# own that accelctl runs in its place: only it links libmosquitto.
add_executable(accelctl-fleet accelctl_fleet_main.cpp)
target_link_libraries(accelctl-fleet PRIVATE acceld_mqtt CLI11::CLI11)
add_dependencies(accelctl accelctl-fleet)
target_compile_definitions(accelctl PRIVATE ACCELD_LIBEXECDIR="${CMAKE_INSTALL_FULL_LIBEXECDIR}/acceld")
install(TARGETS accelctl-fleet RUNTIME DESTINATION ${CMAKE_INSTALL_LIBEXECDIR}/acceld)
