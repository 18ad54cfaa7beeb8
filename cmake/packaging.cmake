# SPDX-License-Identifier: MIT
# CPack: the Debian package acceld_VERSION_ARCH.deb, with the maintainer scripts, copyright file and
# changelog of packaging/debian/ and the dependencies that dpkg-shlibdeps reads off the binaries.
# packaging/build-deb.sh configures a build for /usr and runs `cpack -G DEB` in it.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME acceld)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_DESCRIPTION}")
# The extended description under the summary, one line of it per line here (lintian wants at most 80
# columns).
string(CONCAT CPACK_DEBIAN_PACKAGE_DESCRIPTION
       "acceld reads an ADXL345 accelerometer over I2C (i2c-dev), takes its samples\n"
       "from the FIFO on the interrupt pin (libgpiod), calibrates it and serves\n"
       "pitch, roll and accelerations as JSON on a Unix socket, under systemd socket\n"
       "activation. accelctl is its client, and runs the guided calibration and the\n"
       "offline tools (probe, fit).")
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
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# systemd-sysusers and udevadm run in postinst; deb-systemd-helper and deb-systemd-invoke come from
# init-system-helpers, which is essential; the rest comes from dpkg-shlibdeps.
set(CPACK_DEBIAN_PACKAGE_DEPENDS "systemd")
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "udev")
set(CPACK_DEBIAN_PACKAGE_SUGGESTS "i2c-tools")
if(ACCELD_DEB_ARCHITECTURE)  # set by cmake/toolchain-arm64.cmake for a cross build
  set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE ${ACCELD_DEB_ARCHITECTURE})
endif()

# The changelog's latest entry is the package's version: a release bumps both.
set(acceld_changelog ${PROJECT_SOURCE_DIR}/packaging/debian/changelog)
file(STRINGS ${acceld_changelog} acceld_changelog_head LIMIT_COUNT 1)
if(NOT acceld_changelog_head MATCHES "^acceld \\(${PROJECT_VERSION}\\) ")
  message(FATAL_ERROR "packaging/debian/changelog starts with \"${acceld_changelog_head}\": its latest "
                      "entry must be version ${PROJECT_VERSION} (project() in CMakeLists.txt)")
endif()
# /usr/share/doc/acceld: the copyright file, and the changelog compressed as policy asks (a native
# package's is changelog.gz; gzip -9n, so that no timestamp is kept).
set(acceld_docdir ${CMAKE_INSTALL_DATAROOTDIR}/doc/acceld)
add_custom_command(OUTPUT ${PROJECT_BINARY_DIR}/packaging/changelog.gz
                   COMMAND sh -c "gzip -9n -c \"$0\" >\"$1\"" ${acceld_changelog}
                           ${PROJECT_BINARY_DIR}/packaging/changelog.gz
                   DEPENDS ${acceld_changelog}
                   COMMENT "Compressing the Debian changelog"
                   VERBATIM)
add_custom_target(package_changelog ALL DEPENDS ${PROJECT_BINARY_DIR}/packaging/changelog.gz)
install(FILES ${PROJECT_BINARY_DIR}/packaging/changelog.gz ${PROJECT_SOURCE_DIR}/packaging/debian/copyright
        DESTINATION ${acceld_docdir})

set(acceld_control_extra)
foreach(script postinst prerm postrm)
  list(APPEND acceld_control_extra ${PROJECT_SOURCE_DIR}/packaging/debian/${script})
endforeach()
if(EXISTS ${PROJECT_SOURCE_DIR}/config/acceld.toml)
  file(WRITE ${PROJECT_BINARY_DIR}/packaging/conffiles "${CMAKE_INSTALL_FULL_SYSCONFDIR}/acceld/acceld.toml\n")
  list(APPEND acceld_control_extra ${PROJECT_BINARY_DIR}/packaging/conffiles)
endif()
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA "${acceld_control_extra}")
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)

include(CPack)
