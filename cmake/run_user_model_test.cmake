# Imports a user's CellML model with scripts/myocem-import-cellml into a
# shared library, runs a study that loads it, and checks that the action
# potential fired (peak Vm above 0 mV).
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK})
file(COPY ${SOURCE}/tests/user_model/user_model.prm DESTINATION ${WORK})
execute_process(COMMAND ${SOURCE}/scripts/myocem-import-cellml
                        ${SOURCE}/tests/user_model/user_squid_axon.roles -o ${WORK}/libuser_squid_axon.so
                RESULT_VARIABLE status)
if(NOT status EQUAL 0)
  message(FATAL_ERROR "import failed")
endif()
execute_process(COMMAND ${MYOCEM} ${WORK}/user_model.prm -o ${WORK}/out RESULT_VARIABLE status)
if(NOT status EQUAL 0)
  message(FATAL_ERROR "the study with the user's model failed")
endif()
file(READ ${WORK}/out/summary.json summary)
string(REGEX MATCH "\"peak_Vm_mV\": ([-0-9.e]+)" _ "${summary}")
if(NOT CMAKE_MATCH_1 GREATER 20)
  message(FATAL_ERROR "no action potential: ${summary}")
endif()
message(STATUS "user model fired: peak Vm ${CMAKE_MATCH_1} mV")
