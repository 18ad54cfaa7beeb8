# SPDX-License-Identifier: MIT
# acceld_daemon and acceld: configuration, the sensor runtime, the calibration store and controller
# (over the session's pose sequencing), and the event loop serving the clients. acceld_main.cpp alone
# decides between the real sensor and the simulated one.
set(daemon_sources
    calibration_controller.cpp
    calibration_session.cpp
    calibration_store.cpp
    adxl345_backend.cpp
    client_table.cpp
    config.cpp
    fanout.cpp
    health_watch.cpp
    iio_backend.cpp
    level_controller.cpp
    level_session.cpp
    level_store.cpp
    listener.cpp
    log.cpp
    sensor_runtime.cpp
    sensor_source.cpp
    server.cpp
    service_status.cpp
    steady_reads.cpp
    tilt_alarms.cpp)
add_library(acceld_daemon STATIC ${daemon_sources})
target_compile_definitions(acceld_daemon PUBLIC ACCELD_VERSION="${PROJECT_VERSION}")
target_link_libraries(acceld_daemon PUBLIC acceld_common acceld_protocol acceld_driver acceld_sim acceld_calib
                      Eigen3::Eigen nlohmann_json::nlohmann_json tomlplusplus::tomlplusplus CLI11::CLI11
                      PkgConfig::SYSTEMD Threads::Threads)
add_executable(acceld acceld_main.cpp)
target_link_libraries(acceld PRIVATE acceld_daemon)
