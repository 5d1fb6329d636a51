# Runs myocem on a bad PRM and checks that it is refused: exit status 2, the
# message given on the first line of the file as "# expect: REGEX" on stderr,
# and no output directory created. With RANKS and MPIEXEC, on that many
# MPI ranks (input that only a parallel run can refuse).
file(REMOVE_RECURSE ${OUTPUT})
file(STRINGS ${PRM} first_line LIMIT_COUNT 1)
string(REGEX REPLACE "^# *expect: *" "" expected "${first_line}")
set(launcher)
if(RANKS)
  set(launcher ${MPIEXEC} --allow-run-as-root --oversubscribe -np ${RANKS})
endif()
execute_process(COMMAND ${launcher} ${MYOCEM} ${PRM} -o ${OUTPUT}
                RESULT_VARIABLE status ERROR_VARIABLE errors OUTPUT_VARIABLE out)
if(NOT status EQUAL 2)
  message(FATAL_ERROR "expected exit status 2, got ${status}\n${errors}")
endif()
if(NOT errors MATCHES "${expected}")
  message(FATAL_ERROR "message does not match '${expected}':\n${errors}")
endif()
if(EXISTS ${OUTPUT})
  message(FATAL_ERROR "output directory ${OUTPUT} was created for bad input")
endif()
message(STATUS "refused as expected: ${errors}")
