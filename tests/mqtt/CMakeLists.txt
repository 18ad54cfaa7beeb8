# SPDX-License-Identifier: MIT
# mqtt_tests: the bridge's pieces. mqtt_broker_tests: the real acceld-mqtt against Debian's mosquitto,
# started by each test on 127.0.0.1 at a free port with its own configuration (TLS certificates and
# password files made in the test with openssl and mosquitto_passwd), and acceld --simulate boards.
# The 16-board fleet case is labelled "long"; `ctest -L mqtt -LE long` runs the quick ones.
add_executable(mqtt_tests mqtt_unit_test.cpp hostile_unit_test.cpp)
target_link_libraries(mqtt_tests PRIVATE acceld_mqtt GTest::gtest_main)
gtest_discover_tests(mqtt_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS mqtt TIMEOUT 60)
# The fleet view against hostile payloads.
target_sources(mqtt_tests PRIVATE fleet_view_test.cpp)

# accelctl fleet is accelctl-fleet, which alone links libmosquitto.
add_test(NAME mqtt.fleet_program
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/fleet_program_test.sh $<TARGET_FILE:accelctl>
                 $<TARGET_FILE:accelctl-fleet> ${CMAKE_INSTALL_FULL_LIBEXECDIR}/acceld/accelctl-fleet)
set_tests_properties(mqtt.fleet_program PROPERTIES LABELS mqtt TIMEOUT 60)

# The unit: systemd-analyze verify, and security at most 2.0.
find_program(SYSTEMD_ANALYZE systemd-analyze)
if(SYSTEMD_ANALYZE)
  add_test(NAME mqtt_unit_check
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check-unit.sh ${PROJECT_BINARY_DIR}/systemd $<TARGET_FILE:acceld-mqtt>)
  set_tests_properties(mqtt_unit_check PROPERTIES LABELS "mqtt;systemd")
endif()

find_program(MOSQUITTO_BROKER mosquitto PATHS /usr/sbin /usr/local/sbin)
find_program(MOSQUITTO_PASSWD mosquitto_passwd)
find_program(OPENSSL openssl)
# Not in a cross build: the broker is the build machine's, the boards would run under qemu-user.
if(CMAKE_CROSSCOMPILING OR NOT TARGET hardening_harness OR NOT MOSQUITTO_BROKER OR NOT MOSQUITTO_PASSWD
   OR NOT OPENSSL)
  message(STATUS "mqtt_broker_tests: needs mosquitto, mosquitto_passwd and openssl, natively; not built")
  return()
endif()
# The broker, boards and subscriber of the tests, shared with bench/mqtt_bench.
add_library(mqtt_fixture STATIC mqtt_fixture.cpp)
target_link_libraries(mqtt_fixture PUBLIC acceld_mqtt hardening_harness Threads::Threads)
target_compile_definitions(mqtt_fixture PRIVATE
  ACCELD_MQTT_PATH="$<TARGET_FILE:acceld-mqtt>"
  MOSQUITTO_PATH="${MOSQUITTO_BROKER}"
  MOSQUITTO_PASSWD_PATH="${MOSQUITTO_PASSWD}"
  OPENSSL_PATH="${OPENSSL}")
add_dependencies(mqtt_fixture acceld-mqtt acceld)
add_executable(mqtt_broker_tests broker_test.cpp fleet_test.cpp hostile_broker_test.cpp)
target_link_libraries(mqtt_broker_tests PRIVATE mqtt_fixture GTest::gtest_main)
target_compile_definitions(mqtt_broker_tests PRIVATE ACCELD_MQTT_PATH="$<TARGET_FILE:acceld-mqtt>")
# The fleet view's hostile cases run accelctl itself for the live view.
target_sources(mqtt_broker_tests PRIVATE fleet_command_test.cpp)
target_compile_definitions(mqtt_broker_tests PRIVATE ACCELCTL_PATH="$<TARGET_FILE:accelctl>")
add_dependencies(mqtt_broker_tests accelctl)
gtest_discover_tests(mqtt_broker_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "-Fleet.*"
                     PROPERTIES LABELS mqtt TIMEOUT 120)
gtest_discover_tests(mqtt_broker_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "Fleet.*"
                     PROPERTIES LABELS "mqtt;long" TIMEOUT 300)
