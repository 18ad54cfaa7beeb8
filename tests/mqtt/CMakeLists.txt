# mqtt_tests: the bridge's pieces. mqtt_broker_tests: the real acceld-mqtt against Debian's mosquitto,
# started by each test on 127.0.0.1 at a free port with its own configuration (TLS certificates and
# password files made in the test with openssl and mosquitto_passwd), and acceld --simulate boards.
# The 16-board fleet case is labelled "long"; `ctest -L mqtt -LE long` runs the quick ones.
add_executable(mqtt_tests mqtt_unit_test.cpp)
target_link_libraries(mqtt_tests PRIVATE acceld_mqtt GTest::gtest_main)
gtest_discover_tests(mqtt_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS mqtt TIMEOUT 60)

find_program(MOSQUITTO_BROKER mosquitto PATHS /usr/sbin /usr/local/sbin)
find_program(MOSQUITTO_PASSWD mosquitto_passwd)
find_program(OPENSSL openssl)
if(NOT TARGET hardening_harness OR NOT MOSQUITTO_BROKER OR NOT MOSQUITTO_PASSWD OR NOT OPENSSL)
  message(STATUS "mqtt_broker_tests: needs mosquitto, mosquitto_passwd and openssl; not built")
  return()
endif()
add_executable(mqtt_broker_tests broker_test.cpp fleet_test.cpp mqtt_fixture.cpp)
target_link_libraries(mqtt_broker_tests PRIVATE acceld_mqtt hardening_harness GTest::gtest_main Threads::Threads)
target_compile_definitions(mqtt_broker_tests PRIVATE
  ACCELD_MQTT_PATH="$<TARGET_FILE:acceld-mqtt>"
  MOSQUITTO_PATH="${MOSQUITTO_BROKER}"
  MOSQUITTO_PASSWD_PATH="${MOSQUITTO_PASSWD}"
  OPENSSL_PATH="${OPENSSL}")
add_dependencies(mqtt_broker_tests acceld-mqtt acceld)
gtest_discover_tests(mqtt_broker_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "-Fleet*"
                     PROPERTIES LABELS mqtt TIMEOUT 120)
gtest_discover_tests(mqtt_broker_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "Fleet*"
                     PROPERTIES LABELS "mqtt;long" TIMEOUT 300)
