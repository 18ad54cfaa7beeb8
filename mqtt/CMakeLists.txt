# SPDX-License-Identifier: MIT
# acceld_mqtt: the MQTT bridge's pieces (settings, payloads and discovery, the bounded queue, the
# broker and acceld connections, the event loop) and the fleet view behind `accelctl fleet`;
# acceld-mqtt is a thin main over it. The bridge is a client of acceld's socket and links nothing of the
# daemon.
pkg_check_modules(MOSQUITTO REQUIRED IMPORTED_TARGET libmosquitto>=2.0)
add_library(acceld_mqtt STATIC
  acceld_link.cpp
  alarm_payload.cpp
  bridge.cpp
  bridge_config.cpp
  fleet_command.cpp
  fleet_view.cpp
  mqtt_client.cpp
  payloads.cpp
  text.cpp)
target_compile_definitions(acceld_mqtt PRIVATE ACCELD_VERSION="${PROJECT_VERSION}")
target_link_libraries(acceld_mqtt PUBLIC acceld_common PkgConfig::MOSQUITTO nlohmann_json::nlohmann_json
                      tomlplusplus::tomlplusplus CLI11::CLI11)
add_executable(acceld-mqtt acceld_mqtt_main.cpp)
target_link_libraries(acceld-mqtt PRIVATE acceld_mqtt PkgConfig::SYSTEMD)
