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
# `accelctl fleet` is the MQTT bridge's view of every board (mqtt/fleet_command.h).
target_link_libraries(accelctl PRIVATE acceld_cli acceld_mqtt)
