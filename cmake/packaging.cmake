# SPDX-License-Identifier: MIT
# CPack: the Debian packages, one per install component, from one `cpack -G DEB`:
#   acceld_VERSION_ARCH.deb          the daemon, accelctl, acceld-mqtt, units, configuration, guides
#   libacceld0_VERSION_ARCH.deb      the client library libacceld.so.0 (symbols file, ldconfig trigger)
#   libacceld-dev_VERSION_ARCH.deb   its header, acceld.pc, libacceld(3) and the C examples
#   python3-acceld_VERSION_all.deb   the acceld Python package and its examples
# each with the copyright file and changelog of packaging/debian/, and the dependencies that
# dpkg-shlibdeps reads off the binaries. packaging/build-deb.sh configures a build for /usr and runs
# `cpack -G DEB` in it.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME acceld)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(acceld_packages acceld libacceld0 libacceld-dev python3-acceld)
set(CPACK_COMPONENTS_ALL ${acceld_packages})
# Each package's description: its summary line, then the extended text, one line of it per line here
# (lintian wants at most 80 columns). CPack puts CPACK_PACKAGE_DESCRIPTION_SUMMARY in front of a
# component's description unless it is CPack's own default string (which PROJECT_DESCRIPTION would
# replace), so it is set to that string and the summaries live in the descriptions alone.
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${CMAKE_PROJECT_NAME} built using CMake")
string(CONCAT CPACK_DEBIAN_ACCELD_DESCRIPTION
       "${PROJECT_DESCRIPTION}\n"
       "acceld reads an ADXL345 accelerometer over I2C (i2c-dev), takes its samples\n"
       "from the FIFO on the interrupt pin (libgpiod), calibrates it and serves\n"
       "pitch, roll and accelerations as JSON on a Unix socket, under systemd socket\n"
       "activation. accelctl is its client, and runs the guided calibration and the\n"
       "offline tools (probe, fit).")
string(CONCAT CPACK_DEBIAN_LIBACCELD0_DESCRIPTION
       "client library for acceld, the calibrated tilt sensor daemon\n"
       "libacceld reads calibrated pitch, roll and accelerations from acceld's Unix\n"
       "socket: one-shot reads, a stream at a chosen rate with a file descriptor for\n"
       "the program's own event loop, the daemon's status and its guided\n"
       "calibration. A plain C API without allocation per sample.\n"
       ".\n"
       "This package holds the shared library.")
string(CONCAT CPACK_DEBIAN_LIBACCELD-DEV_DESCRIPTION
       "client library for acceld, the calibrated tilt sensor daemon (development)\n"
       "libacceld reads calibrated pitch, roll and accelerations from acceld's Unix\n"
       "socket: one-shot reads, a stream at a chosen rate with a file descriptor for\n"
       "the program's own event loop, the daemon's status and its guided\n"
       "calibration.\n"
       ".\n"
       "This package holds the header acceld/acceld.h, acceld.pc for pkg-config, the\n"
       "manual page libacceld(3) and example programs.")
string(CONCAT CPACK_DEBIAN_PYTHON3-ACCELD_DESCRIPTION
       "Python client of acceld, the calibrated tilt sensor daemon\n"
       "The acceld module reads calibrated pitch and roll from acceld's Unix socket:\n"
       "acceld.Client for one-shot reads, a stream of Sample dataclasses at a chosen\n"
       "rate, the daemon's status and its guided calibration; acceld.AsyncClient for\n"
       "asyncio. Pure Python, standard library only, with type hints.")
# The address the project's own commits carry; a distributor configures their own.
set(ACCELD_PACKAGE_CONTACT "acceld maintainers <maintainers@users.noreply.acceld.example>"
    CACHE STRING "Maintainer field of the package: NAME <ADDRESS>")
if(ACCELD_PACKAGE_CONTACT STREQUAL "acceld maintainers <acceld@localhost>") # an earlier default
  set_property(CACHE ACCELD_PACKAGE_CONTACT PROPERTY VALUE
               "acceld maintainers <maintainers@users.noreply.acceld.example>")
endif()
set(CPACK_PACKAGE_CONTACT "${ACCELD_PACKAGE_CONTACT}")
set(CPACK_DEBIAN_PACKAGE_MAINTAINER "${ACCELD_PACKAGE_CONTACT}")
# The units name the binaries by their configured paths, so the package keeps that prefix.
set(CPACK_PACKAGING_INSTALL_PREFIX ${CMAKE_INSTALL_PREFIX})
set(CPACK_STRIP_FILES ON)

set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
foreach(package ${acceld_packages})
  string(TOUPPER ${package} component)
  set(CPACK_DEBIAN_${component}_PACKAGE_NAME ${package})
endforeach()
if(ACCELD_DEB_ARCHITECTURE)  # set by cmake/toolchain-arm64.cmake for a cross build
  set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE ${ACCELD_DEB_ARCHITECTURE})
endif()

# acceld: systemd-sysusers and udevadm run in postinst; deb-systemd-helper and deb-systemd-invoke come
# from init-system-helpers, which is essential; the rest comes from dpkg-shlibdeps.
set(CPACK_DEBIAN_ACCELD_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_ACCELD_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_ACCELD_PACKAGE_DEPENDS "systemd")
set(CPACK_DEBIAN_ACCELD_PACKAGE_RECOMMENDS "udev")
set(CPACK_DEBIAN_ACCELD_PACKAGE_SUGGESTS "i2c-tools, libacceld-dev, python3-acceld")

# libacceld0: only libc (dpkg-shlibdeps); the symbols file says which release brought each symbol, so
# that a program built against this one depends on what it uses, the shlibs file is the fallback for
# tools that read only that; ldconfig runs as a trigger. cmake/deb-finish.cmake removes the ldconfig
# calls CPack writes into its maintainer scripts and adds Multi-Arch: same to it and libacceld-dev.
set(CPACK_DEBIAN_PACKAGE_GENERATE_SHLIBS ON)
set(CPACK_DEBIAN_PACKAGE_GENERATE_SHLIBS_POLICY ">=")
set(CPACK_DEBIAN_LIBACCELD0_PACKAGE_SECTION libs)
set(CPACK_DEBIAN_LIBACCELD0_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_LIBACCELD0_PACKAGE_SUGGESTS "acceld")
# libacceld-dev: the library of exactly this version.
set(CPACK_DEBIAN_LIBACCELD-DEV_PACKAGE_SECTION libdevel)
set(CPACK_DEBIAN_LIBACCELD-DEV_PACKAGE_DEPENDS "libacceld0 (= ${PROJECT_VERSION})")
set(CPACK_DEBIAN_LIBACCELD-DEV_PACKAGE_SUGGESTS "acceld, pkg-config")
# python3-acceld: pure Python, for any architecture; Python 3.11 (tomllib-era typing, asyncio.timeout).
set(CPACK_DEBIAN_PYTHON3-ACCELD_PACKAGE_SECTION python)
set(CPACK_DEBIAN_PYTHON3-ACCELD_PACKAGE_ARCHITECTURE all)
set(CPACK_DEBIAN_PYTHON3-ACCELD_PACKAGE_DEPENDS "python3:any (>= 3.11~)")
set(CPACK_DEBIAN_PYTHON3-ACCELD_PACKAGE_SUGGESTS "acceld")

# The changelog's latest entry is the package's version: a release bumps both.
set(acceld_changelog ${PROJECT_SOURCE_DIR}/packaging/debian/changelog)
file(STRINGS ${acceld_changelog} acceld_changelog_head LIMIT_COUNT 1)
if(NOT acceld_changelog_head MATCHES "^acceld \\(${PROJECT_VERSION}\\) ")
  message(FATAL_ERROR "packaging/debian/changelog starts with \"${acceld_changelog_head}\": its latest "
                      "entry must be version ${PROJECT_VERSION} (project() in CMakeLists.txt)")
endif()
# /usr/share/doc/PACKAGE: the copyright file, and the changelog compressed as policy asks (a native
# package's is changelog.gz; gzip -9n, so that no timestamp is kept).
add_custom_command(OUTPUT ${PROJECT_BINARY_DIR}/packaging/changelog.gz
                   COMMAND sh -c "gzip -9n -c \"$0\" >\"$1\"" ${acceld_changelog}
                           ${PROJECT_BINARY_DIR}/packaging/changelog.gz
                   DEPENDS ${acceld_changelog}
                   COMMENT "Compressing the Debian changelog"
                   VERBATIM)
add_custom_target(package_changelog ALL DEPENDS ${PROJECT_BINARY_DIR}/packaging/changelog.gz)
foreach(package ${acceld_packages})
  install(FILES ${PROJECT_BINARY_DIR}/packaging/changelog.gz ${PROJECT_SOURCE_DIR}/packaging/debian/copyright
          DESTINATION ${CMAKE_INSTALL_DATAROOTDIR}/doc/${package} COMPONENT ${package})
endforeach()

set(acceld_control_extra)
foreach(script postinst prerm postrm)
  list(APPEND acceld_control_extra ${PROJECT_SOURCE_DIR}/packaging/debian/${script})
endforeach()
if(EXISTS ${PROJECT_SOURCE_DIR}/config/acceld.toml)
  file(WRITE ${PROJECT_BINARY_DIR}/packaging/conffiles "${CMAKE_INSTALL_FULL_SYSCONFDIR}/acceld/acceld.toml\n")
  list(APPEND acceld_control_extra ${PROJECT_BINARY_DIR}/packaging/conffiles)
endif()
set(CPACK_DEBIAN_ACCELD_PACKAGE_CONTROL_EXTRA "${acceld_control_extra}")
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
set(CPACK_POST_BUILD_SCRIPTS ${PROJECT_SOURCE_DIR}/cmake/deb-finish.cmake)
set(CPACK_DEBIAN_LIBACCELD0_PACKAGE_CONTROL_EXTRA)
foreach(file symbols triggers)
  list(APPEND CPACK_DEBIAN_LIBACCELD0_PACKAGE_CONTROL_EXTRA ${PROJECT_SOURCE_DIR}/packaging/debian/libacceld0/${file})
endforeach()
set(CPACK_DEBIAN_PYTHON3-ACCELD_PACKAGE_CONTROL_EXTRA ${PROJECT_SOURCE_DIR}/packaging/debian/python3-acceld/postinst
    ${PROJECT_SOURCE_DIR}/packaging/debian/python3-acceld/prerm)

include(CPack)
