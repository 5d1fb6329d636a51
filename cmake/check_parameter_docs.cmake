# Regenerates the parameter reference into WORK and compares it with the
# committed doc/parameters/: a declaration changed without its page fails.
file(REMOVE_RECURSE ${WORK})
execute_process(COMMAND ${SOURCE}/scripts/generate-parameter-docs --myocem ${MYOCEM} ${WORK}
  RESULT_VARIABLE status)
if(NOT status EQUAL 0)
  message(FATAL_ERROR "scripts/generate-parameter-docs failed")
endif()
file(GLOB generated RELATIVE ${WORK} ${WORK}/*.md)
file(GLOB committed RELATIVE ${SOURCE}/doc/parameters ${SOURCE}/doc/parameters/*.md)
list(SORT generated)
list(SORT committed)
if(NOT generated STREQUAL committed)
  message(FATAL_ERROR "doc/parameters/ holds ${committed}, the program declares ${generated}: "
                      "run scripts/generate-parameter-docs")
endif()
foreach(page ${generated})
  file(READ ${WORK}/${page} new)
  file(READ ${SOURCE}/doc/parameters/${page} old)
  if(NOT new STREQUAL old)
    message(FATAL_ERROR "doc/parameters/${page} is not what the program declares: run scripts/generate-parameter-docs")
  endif()
endforeach()
message(STATUS "doc/parameters/ is up to date (${generated})")
