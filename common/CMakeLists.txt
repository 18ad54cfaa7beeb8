# SPDX-License-Identifier: MIT
# Vocabulary shared by every component: errors as values, the injected clock, and opening the files a
# user names.
add_library(acceld_common STATIC regular_file.cpp)
target_include_directories(acceld_common PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_features(acceld_common PUBLIC cxx_std_20)
