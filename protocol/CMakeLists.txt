# SPDX-License-Identifier: MIT
# acceld_protocol: the wire (docs/PROTOCOL.md). Every object a client or the daemon sends is parsed or
# written here, one writer per object class; and the client's side of the socket. No server, no
# libsystemd: accelctl and any bridge link it alone.
add_library(acceld_protocol STATIC
  client_connection.cpp
  protocol.cpp
  replies.cpp)
target_compile_definitions(acceld_protocol PUBLIC ACCELD_VERSION="${PROJECT_VERSION}")
target_link_libraries(acceld_protocol PUBLIC acceld_common acceld_calib Eigen3::Eigen nlohmann_json::nlohmann_json)
