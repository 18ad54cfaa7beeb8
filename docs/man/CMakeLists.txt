# SPDX-License-Identifier: MIT
# Manual pages: every docs/man/NAME.SECTION.scd is rendered with scdoc into NAME.SECTION, compressed
# the way Debian installs pages (gzip -9n) and installed into man/manSECTION; a CTest checks that each
# page renders without a warning from man and groff.
option(ACCELD_MAN_PAGES "Render and install the manual pages (needs scdoc)" ON)
if(NOT ACCELD_MAN_PAGES)
  return()
endif()
find_program(SCDOC scdoc)
find_program(GZIP gzip REQUIRED)
if(NOT SCDOC)
  message(FATAL_ERROR "scdoc renders the manual pages: apt-get install scdoc (tools/install-deps.sh), "
                      "or configure with -DACCELD_MAN_PAGES=OFF")
endif()

# The pages carry the date of the latest packaging/debian/changelog entry, so that a rebuild of the same
# release makes the same bytes.
set(man_date_epoch "")
find_program(DPKG_PARSECHANGELOG dpkg-parsechangelog)
if(DPKG_PARSECHANGELOG AND EXISTS ${PROJECT_SOURCE_DIR}/packaging/debian/changelog)
  execute_process(COMMAND ${DPKG_PARSECHANGELOG} -l ${PROJECT_SOURCE_DIR}/packaging/debian/changelog
                          -S Timestamp
                  OUTPUT_VARIABLE man_date_epoch OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
endif()
if(man_date_epoch STREQUAL "")
  set(render_env "")
else()
  set(render_env SOURCE_DATE_EPOCH=${man_date_epoch})
endif()

file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.scd)
set(pages)
set(compressed)
foreach(source ${sources})
  get_filename_component(file ${source} NAME)
  if(NOT file MATCHES "^(.+)\\.([1-9][a-z]*)\\.scd$")
    message(FATAL_ERROR "docs/man/${file}: a page is named NAME.SECTION.scd")
  endif()
  set(page ${CMAKE_MATCH_1}.${CMAKE_MATCH_2})
  string(SUBSTRING ${CMAKE_MATCH_2} 0 1 section)
  set(out ${CMAKE_CURRENT_BINARY_DIR}/${page})
  add_custom_command(OUTPUT ${out} ${out}.gz
                     COMMAND ${CMAKE_COMMAND} -E env ${render_env} sh -c
                             "\"$0\" <\"$2\" >\"$3\" && \"$1\" -9n -c \"$3\" >\"$3.gz\"" ${SCDOC} ${GZIP}
                             ${source} ${out}
                     DEPENDS ${source}
                     COMMENT "Rendering the manual page ${page}"
                     VERBATIM)
  list(APPEND pages ${out})
  list(APPEND compressed ${out}.gz)
  # Section 3 documents libacceld's C API: it goes with the header, in libacceld-dev.
  if(section STREQUAL "3")
    install(FILES ${out}.gz DESTINATION ${CMAKE_INSTALL_MANDIR}/man${section} COMPONENT libacceld-dev)
  else()
    install(FILES ${out}.gz DESTINATION ${CMAKE_INSTALL_MANDIR}/man${section})
  endif()
endforeach()
add_custom_target(man_pages ALL DEPENDS ${pages} ${compressed})

if(ACCELD_BUILD_TESTS)
  enable_testing()
  add_test(NAME man_pages_render COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check-man-pages.sh ${pages})
endif()
