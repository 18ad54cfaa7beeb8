# SPDX-License-Identifier: MIT
# CPack post-build script (CPACK_POST_BUILD_SCRIPTS): gives the library packages what CPack 3.25 cannot
# write. libacceld0 and libacceld-dev get "Multi-Arch: same" (their files live in multiarch paths, so
# the amd64 and arm64 builds install side by side); libacceld0 loses the postinst and postrm that call
# ldconfig, which CPack writes for any shared library and Debian has replaced with the ldconfig
# trigger in its triggers file. Each package is unpacked with dpkg-deb and packed again, owned by root;
# the files and their md5sums stay as CPack made them.
foreach(deb IN LISTS CPACK_PACKAGE_FILES)
  get_filename_component(name "${deb}" NAME)
  if(NOT name MATCHES "^libacceld(0|-dev)_.*\\.deb$")
    continue()
  endif()
  set(tree "${deb}.tree")
  file(REMOVE_RECURSE "${tree}")
  execute_process(COMMAND dpkg-deb -R "${deb}" "${tree}" COMMAND_ERROR_IS_FATAL ANY)
  file(READ "${tree}/DEBIAN/control" control)
  if(NOT control MATCHES "\nMulti-Arch:")
    string(REGEX REPLACE "\n(Package: [^\n]*)\n" "\n\\1\nMulti-Arch: same\n" control "\n${control}")
    string(SUBSTRING "${control}" 1 -1 control)
    file(WRITE "${tree}/DEBIAN/control" "${control}")
  endif()
  if(name MATCHES "^libacceld0_")
    file(REMOVE "${tree}/DEBIAN/postinst" "${tree}/DEBIAN/postrm")
  endif()
  execute_process(COMMAND dpkg-deb --root-owner-group -Zxz -b "${tree}" "${deb}" OUTPUT_QUIET COMMAND_ERROR_IS_FATAL ANY)
  file(REMOVE_RECURSE "${tree}")
endforeach()
