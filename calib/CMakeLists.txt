# SPDX-License-Identifier: MIT
# acceld_calib: the pure calibration library (recordings, static detection, fits, coefficient
# files, reports). No device, no sockets; deterministic for a given seed.
add_library(acceld_calib STATIC
  recording.cpp
  static_detector.cpp
  model.cpp
  pso.cpp
  least_squares.cpp
  six_position.cpp
  procrustes.cpp
  calibrator.cpp
  pose_design.cpp
  reading.cpp
  steady_reading.cpp
  tilt_reference.cpp
  coefficients_file.cpp
  physical_errors.cpp
  svg_report.cpp
  allan_deviation.cpp
  calibration_health.cpp
  tilt_alarm.cpp
  noise_report.cpp)
target_link_libraries(acceld_calib PUBLIC acceld_common Eigen3::Eigen nlohmann_json::nlohmann_json)
# sqrt without errno lets the fitness loop vectorise; the library never reads errno after math calls.
target_compile_options(acceld_calib PRIVATE -fno-math-errno)
