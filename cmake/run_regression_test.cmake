# Runs myocem on PRM (on RANKS MPI ranks) into OUTPUT and compares
# OUTPUT/summary.json with REFERENCE.summary.json using numdiff, with the
# options in REFERENCE.numdiff if that file exists (default: -r 1e-6 -a 1e-10).
# The exit status must be 0, or the number in REFERENCE.status if that file
# exists (3: a run that reports a figure as null on purpose).
file(REMOVE_RECURSE ${OUTPUT})
if(RANKS GREATER 1)
  separate_arguments(flags UNIX_COMMAND "${MPI_FLAGS}")
  set(command ${MPIEXEC} ${flags} -np ${RANKS} ${MYOCEM} ${PRM} -o ${OUTPUT})
else()
  set(command ${MYOCEM} ${PRM} -o ${OUTPUT})
endif()
execute_process(COMMAND ${command} RESULT_VARIABLE status)
set(expected_status 0)
if(EXISTS ${REFERENCE}.status)
  file(READ ${REFERENCE}.status expected_status)
  string(STRIP "${expected_status}" expected_status)
endif()
if(NOT status EQUAL expected_status)
  message(FATAL_ERROR "myocem exited with status ${status}, expected ${expected_status}")
endif()
set(options -r 1e-6 -a 1e-10)
if(EXISTS ${REFERENCE}.numdiff)
  file(READ ${REFERENCE}.numdiff text)
  string(STRIP "${text}" text)
  separate_arguments(options UNIX_COMMAND "${text}")
endif()
# The per-rank costs (max_rank_*) depend on the rank count and on the
# layout of every class that holds fiber data; tests/scaling checks them.
# Both files are compared without them, and without the keys that
# REFERENCE.ignore names, one per line (the solver's own counts, where a
# test compares another linear solver with the reference's).
set(ignored "\"max_rank_")
if(EXISTS ${REFERENCE}.ignore)
  file(STRINGS ${REFERENCE}.ignore keys)
  foreach(key ${keys})
    string(APPEND ignored "|\"${key}\"")
  endforeach()
endif()
foreach(name reference output)
  if(name STREQUAL reference)
    file(STRINGS ${REFERENCE}.summary.json lines)
  else()
    file(STRINGS ${OUTPUT}/summary.json lines)
  endif()
  list(FILTER lines EXCLUDE REGEX "${ignored}")
  string(REPLACE ";" "\n" text "${lines}")
  file(WRITE ${OUTPUT}/compared_${name}.json "${text}\n")
endforeach()
execute_process(COMMAND ${NUMDIFF} -q -s " \t\n,:[]{}" ${options}
                        ${OUTPUT}/compared_reference.json ${OUTPUT}/compared_output.json
                RESULT_VARIABLE status)
if(NOT status EQUAL 0)
  execute_process(COMMAND ${NUMDIFF} -s " \t\n,:[]{}" ${options}
                          ${REFERENCE}.summary.json ${OUTPUT}/summary.json)
  message(FATAL_ERROR "summary.json differs from the reference ${REFERENCE}.summary.json")
endif()
