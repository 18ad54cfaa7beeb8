# SPDX-License-Identifier: MIT
# acceld_daemon: configuration, protocol, socket server, calibration session and the accelctl
# commands; the two executables are thin mains over it.
set(daemon_sources
    calibration_session.cpp
    calibration_store.cpp
    client_commands.cpp
    client_connection.cpp
    config.cpp
    fit_command.cpp # accelctl fit (the calibration component's)
    log.cpp
    noise_command.cpp # accelctl noise (the calibration component's)
    probe_command.cpp # accelctl probe (the driver component's)
    protocol.cpp
    sensor_runtime.cpp
    server.cpp)
add_library(acceld_daemon STATIC ${daemon_sources})
target_compile_definitions(acceld_daemon PUBLIC ACCELD_VERSION="${PROJECT_VERSION}")
target_link_libraries(acceld_daemon PUBLIC acceld_common acceld_driver acceld_sim acceld_calib Eigen3::Eigen
                      nlohmann_json::nlohmann_json tomlplusplus::tomlplusplus CLI11::CLI11 PkgConfig::SYSTEMD
                      Threads::Threads)
foreach(program accelctl acceld)
  add_executable(${program} ${program}_main.cpp)
  target_link_libraries(${program} PRIVATE acceld_daemon)
endforeach()
# `accelctl fleet` is the MQTT bridge's view of every board (mqtt/fleet_command.h).
target_link_libraries(accelctl PRIVATE acceld_mqtt)
