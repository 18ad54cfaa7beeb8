# SPDX-License-Identifier: MIT
# CMake toolchain for arm64 (Raspberry Pi OS 64-bit, Debian arm64) with Debian's cross compilers and
# the multiarch :arm64 development packages; tests run under qemu-user.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)

# Libraries and packages of the target only; programs (pkg-config, systemd-analyze) of the host.
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(ENV{PKG_CONFIG_LIBDIR} "/usr/lib/aarch64-linux-gnu/pkgconfig:/usr/share/pkgconfig")

# ctest and gtest_discover_tests run the target's binaries through qemu-user; libc6:arm64 provides
# the dynamic loader at /lib/ld-linux-aarch64.so.1, so no -L prefix is needed.
find_program(ACCELD_QEMU_AARCH64 NAMES qemu-aarch64-static qemu-aarch64 REQUIRED)
set(CMAKE_CROSSCOMPILING_EMULATOR ${ACCELD_QEMU_AARCH64})

set(ACCELD_DEB_ARCHITECTURE arm64)
# Libraries in Debian's multiarch directory, /usr/lib/aarch64-linux-gnu, as a native build puts them in
# /usr/lib/x86_64-linux-gnu: GNUInstallDirs does not choose it when cross-compiling.
set(CMAKE_INSTALL_LIBDIR lib/${CMAKE_LIBRARY_ARCHITECTURE})
