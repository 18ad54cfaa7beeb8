# SPDX-License-Identifier: MIT
# RelWithDebInfo with line tables only: -g becomes -g1 (GCC and clang alike). A directory variable that
# shadows the cache entry, so that a -DCMAKE_<LANG>_FLAGS_RELWITHDEBINFO given on the command line is
# still what is rewritten.
foreach(lang C CXX)
  string(REGEX REPLACE "(^| )-g( |$)" "\\1-g1\\2" CMAKE_${lang}_FLAGS_RELWITHDEBINFO
         "${CMAKE_${lang}_FLAGS_RELWITHDEBINFO}")
endforeach()
