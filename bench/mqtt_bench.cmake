# SPDX-License-Identifier: MIT
# acceld-mqtt's figures (mqtt_bench.cpp): one bridge's CPU and memory at 1 Hz and 40 Hz, and one mosquitto
# with 64 bridges at 10 Hz (messages delivered, latency from each sample's time to the subscriber). Uses
# the MQTT tests' broker and boards, so it is built with the tests.
if(TARGET mqtt_fixture)
  add_executable(mqtt_bench ${CMAKE_CURRENT_LIST_DIR}/mqtt_bench.cpp)
  target_link_libraries(mqtt_bench PRIVATE mqtt_fixture)
  add_custom_target(run_mqtt_bench COMMAND mqtt_bench DEPENDS mqtt_bench USES_TERMINAL)
  add_dependencies(bench run_mqtt_bench)
endif()
