# SPDX-License-Identifier: MIT
# acceld_common: what every component shares. Errors as values (status.h), the injected clock (clock.h),
# the process's CPU time (process_cpu.h), opening and saving the files a user names (regular_file.h), and
# the general tools more than one component uses: the owned file descriptor (unique_fd.h) and the
# lock-free sample ring (ring_buffer.h).
add_library(acceld_common STATIC regular_file.cpp)
target_include_directories(acceld_common PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_features(acceld_common PUBLIC cxx_std_20)
