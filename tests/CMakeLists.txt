# The test suite, driven by ctest:
#  - unit/        GoogleTest unit tests (one executable, each test a ctest test)
#  - regression/  a .prm and the reference summary.json it must reproduce,
#                 compared with numdiff (tolerances in NAME.numdiff, if any;
#                 keys left out in NAME.ignore, if any);
#                 NAME.mpi-N.prm runs on N MPI ranks against NAME's reference
#  - input_errors/ a .prm that must be refused: exit status 2, the message
#                 given on its first line (# expect: REGEX), no output written

find_package(GTest REQUIRED)
find_program(NUMDIFF_EXECUTABLE numdiff REQUIRED)
find_program(MPIEXEC_EXECUTABLE NAMES mpirun mpiexec REQUIRED)

file(GLOB unit_sources ${CMAKE_CURRENT_SOURCE_DIR}/unit/*.cc)
add_executable(myocem-unit-tests ${unit_sources})
deal_ii_setup_target(myocem-unit-tests)
target_link_libraries(myocem-unit-tests myocem GTest::gtest)
set_target_properties(myocem-unit-tests PROPERTIES CXX_STANDARD 17)
target_compile_definitions(myocem-unit-tests PRIVATE
  MYOCEM_SOURCE_DIR="${CMAKE_SOURCE_DIR}" MYOCEM_BINARY="$<TARGET_FILE:myocem-bin>")
include(GoogleTest)
gtest_discover_tests(myocem-unit-tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)
# The fiber ownership's directory and the catalog's searches on several
# ranks: the owners and rows must be those of the lists over all fibers
# (and the Gauss point mean's rows those of its definition).
foreach(ranks 3 4)
  add_test(NAME unit/fiber_ownership.mpi-${ranks}
    COMMAND ${MPIEXEC_EXECUTABLE} --allow-run-as-root --oversubscribe -np ${ranks}
      $<TARGET_FILE:myocem-unit-tests> --gtest_filter=FiberCatalog.*:TerritorySplit.*:LaplaceFibers.CatalogTracedInBlocks*:LaplaceFibers.GhostCells*:SectionSeeds.*:GaussPointMean.*:FiberOwnership.DirectoryGivesTheOwnersOfTheWholeList:FiberOwnership.NodeWorkFromTheCatalogIsThatOfAllFibers)
  set_tests_properties(unit/fiber_ownership.mpi-${ranks} PROPERTIES LABELS unit PROCESSORS 2 TIMEOUT 300)
endforeach()

# The Laplace fibers traced through the ghost cells on 8 ranks, whose
# subdomains the fusiform muscle's fibers run along as well as across.
add_test(NAME unit/laplace_tracing.mpi-8
  COMMAND ${MPIEXEC_EXECUTABLE} --allow-run-as-root --oversubscribe -np 8
    $<TARGET_FILE:myocem-unit-tests> --gtest_filter=LaplaceFibers.GhostCells*)
set_tests_properties(unit/laplace_tracing.mpi-8 PROPERTIES LABELS unit PROCESSORS 2 TIMEOUT 300)

# Geometric multigrid's levels, prolongations and coarse operators on
# several ranks: the direct solver's states, the weighted pressure rows and
# the products of its float block matrices.
add_test(NAME unit/geometric_multigrid.mpi-3
  COMMAND ${MPIEXEC_EXECUTABLE} --allow-run-as-root --oversubscribe -np 3
    $<TARGET_FILE:myocem-unit-tests> --gtest_filter=GeometricMultigrid.ReachesTheDirectSolversState:GeometricMultigrid.PressureResidualWeight*:NodeBlockMatrix.*)
set_tests_properties(unit/geometric_multigrid.mpi-3 PROPERTIES LABELS unit PROCESSORS 2 TIMEOUT 300)

set(MPI_FLAGS --allow-run-as-root --oversubscribe)

file(GLOB regression_prms ${CMAKE_CURRENT_SOURCE_DIR}/regression/*.prm)
foreach(prm ${regression_prms})
  get_filename_component(full ${prm} NAME)
  string(REGEX REPLACE "\\.prm$" "" full ${full})
  set(ranks 1)
  set(reference_name ${full})
  if(full MATCHES "^(.*)\\.mpi-([0-9]+)$")
    set(reference_name ${CMAKE_MATCH_1})
    set(ranks ${CMAKE_MATCH_2})
  endif()
  add_test(NAME regression/${full}
    COMMAND ${CMAKE_COMMAND}
      -DMYOCEM=$<TARGET_FILE:myocem-bin> -DPRM=${prm}
      -DREFERENCE=${CMAKE_CURRENT_SOURCE_DIR}/regression/${reference_name}
      -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/regression/${full}
      -DNUMDIFF=${NUMDIFF_EXECUTABLE} -DRANKS=${ranks}
      -DMPIEXEC=${MPIEXEC_EXECUTABLE} "-DMPI_FLAGS=${MPI_FLAGS}"
      -P ${CMAKE_SOURCE_DIR}/cmake/run_regression_test.cmake)
  set_tests_properties(regression/${full} PROPERTIES LABELS regression PROCESSORS ${ranks})
endforeach()

file(GLOB error_prms ${CMAKE_CURRENT_SOURCE_DIR}/input_errors/*.prm)
# Refused inputs too large to keep in the repository, written here: a line
# of a million characters in an entry name and in a value (refused by its
# length), and subsections nested 100 000 deep.
string(REPEAT "x" 1000000 long_name)
set(generated_errors ${CMAKE_CURRENT_BINARY_DIR}/generated_input_errors)
file(WRITE ${generated_errors}/long_entry_name.prm
  "# expect: long_entry_name.prm:2: no entry 'xxxxxxxxxx\nset ${long_name} = 1\n")
file(WRITE ${generated_errors}/long_value.prm
  "# expect: long_value.prm:4: the value of entry 'Time stepping/End time' has 1000000 characters\n"
  "set Study type = single cell\n"
  "subsection Time stepping\n  set End time = ${long_name}\nend\n")
string(REPEAT "subsection Time stepping\n" 100000 deep)
string(REPEAT "end\n" 100000 ends)
file(WRITE ${generated_errors}/deep_nesting.prm
  "# expect: deep_nesting.prm:4: no subsection 'Time stepping' in subsection 'Time stepping'\n"
  "set Study type = single cell\n${deep}${ends}")
file(WRITE ${generated_errors}/deep_unclosed.prm
  "# expect: deep_unclosed.prm:100002: subsection 'Time stepping' opened on line 100002 is never closed\n"
  "set Study type = single cell\n${deep}")
list(APPEND error_prms ${generated_errors}/long_entry_name.prm ${generated_errors}/long_value.prm
  ${generated_errors}/deep_nesting.prm ${generated_errors}/deep_unclosed.prm)
foreach(prm ${error_prms})
  get_filename_component(name ${prm} NAME_WE)
  add_test(NAME input_error/${name}
    COMMAND ${CMAKE_COMMAND}
      -DMYOCEM=$<TARGET_FILE:myocem-bin> -DPRM=${prm}
      -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/input_errors/${name}
      -P ${CMAKE_SOURCE_DIR}/cmake/run_input_error_test.cmake)
  set_tests_properties(input_error/${name} PROPERTIES LABELS input_error)
endforeach()

# A parallel run with ranks that would own no 3D cell is refused before it
# hangs (6 cells on 8 ranks).
add_test(NAME input_error/fewer_cells_than_ranks.mpi-8
  COMMAND ${CMAKE_COMMAND}
    -DMYOCEM=$<TARGET_FILE:myocem-bin> -DPRM=${CMAKE_CURRENT_SOURCE_DIR}/input_errors/parallel/fewer_cells_than_ranks.prm
    -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/input_errors/fewer_cells_than_ranks -DRANKS=8 -DMPIEXEC=${MPIEXEC_EXECUTABLE}
    -P ${CMAKE_SOURCE_DIR}/cmake/run_input_error_test.cmake)
set_tests_properties(input_error/fewer_cells_than_ranks.mpi-8 PROPERTIES LABELS input_error PROCESSORS 2 TIMEOUT 300)

add_test(NAME user_model/import_cellml
  COMMAND ${CMAKE_COMMAND} -DMYOCEM=$<TARGET_FILE:myocem-bin> -DSOURCE=${CMAKE_SOURCE_DIR}
    -DWORK=${CMAKE_CURRENT_BINARY_DIR}/user_model -P ${CMAKE_SOURCE_DIR}/cmake/run_user_model_test.cmake)
set_tests_properties(user_model/import_cellml PROPERTIES LABELS user_model)

# A material and a study built out of tree (examples/plugin) and loaded at run time.
add_test(NAME user_model/example_plugin
  COMMAND ${CMAKE_COMMAND} -DMYOCEM=$<TARGET_FILE:myocem-bin> -DSOURCE=${CMAKE_SOURCE_DIR}
    -DBUILD=${CMAKE_BINARY_DIR} -DDEAL_II_DIR=${deal.II_DIR} -DWORK=${CMAKE_CURRENT_BINARY_DIR}/example_plugin
    -P ${CMAKE_SOURCE_DIR}/cmake/run_plugin_test.cmake)
set_tests_properties(user_model/example_plugin PROPERTIES LABELS user_model TIMEOUT 600)

# The code generator's own tests (error messages, units, expressions).
add_test(NAME codegen/python_tests
  COMMAND ${Python3_EXECUTABLE} -m unittest discover -s ${CMAKE_CURRENT_SOURCE_DIR}/codegen -v)
set_tests_properties(codegen/python_tests PROPERTIES LABELS codegen
  ENVIRONMENT "PYTHONPATH=${CMAKE_SOURCE_DIR}/source/cell/codegen")

# Every shipped study must stay valid input (examples that do not rot): the
# quick ones run in the regression tests, all of them are checked here.
file(GLOB_RECURSE shipped_prms ${CMAKE_SOURCE_DIR}/prm/*.prm)
foreach(prm ${shipped_prms})
  file(RELATIVE_PATH name ${CMAKE_SOURCE_DIR}/prm ${prm})
  add_test(NAME shipped_prm/${name} COMMAND $<TARGET_FILE:myocem-bin> --check ${prm})
  set_tests_properties(shipped_prm/${name} PROPERTIES LABELS shipped_prm PASS_REGULAR_EXPRESSION "is valid")
endforeach()

# The OpenCMISS-compatible variant of the paper's studies is written from the
# default ones by scripts/make-opencmiss-variant: it must be what the script
# writes from them now (a change of a default study reaches the variant).
add_test(NAME shipped_prm/opencmiss_variant_up_to_date
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/scripts/make-opencmiss-variant --check)
set_tests_properties(shipped_prm/opencmiss_variant_up_to_date PROPERTIES LABELS shipped_prm)

# scripts/paper_results_table.py: the default studies and the variant make one page.
add_test(NAME scripts/paper_results_table
  COMMAND ${Python3_EXECUTABLE} -m unittest discover -s ${CMAKE_CURRENT_SOURCE_DIR}/scripts -v)
set_tests_properties(scripts/paper_results_table PROPERTIES LABELS scripts)

# ParaView: the Fig. 9-like view rendered headless with pvbatch (Debian's
# paraview, python3-paraview and xvfb, installed by scripts/install-dependencies.sh).
find_program(PVBATCH pvbatch)
find_program(XVFB Xvfb)
if(PVBATCH AND XVFB)
  add_test(NAME paraview/render_fig9
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/paraview/render_fig9_test.sh $<TARGET_FILE:myocem-bin>
      ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/paraview)
  set_tests_properties(paraview/render_fig9 PROPERTIES LABELS paraview TIMEOUT 300)
else()
  message(WARNING "pvbatch or Xvfb not found: the ParaView test is left out (scripts/install-dependencies.sh installs them)")
endif()

# HDF5/XDMF output read back by ParaView's XDMF reader (pvpython, from
# the paraview packages): the values of the VTU output, and after a restart.
find_program(PVPYTHON pvpython)
if(PVPYTHON)
  add_test(NAME paraview/xdmf_output
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/paraview/xdmf_output_test.sh $<TARGET_FILE:myocem-bin>
      ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/paraview-xdmf)
  set_tests_properties(paraview/xdmf_output PROPERTIES LABELS paraview PROCESSORS 2 TIMEOUT 600)
  # The output of a chosen subset of the fibers (stride, list), in both formats.
  add_test(NAME paraview/fiber_subset
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/paraview/fiber_subset_test.sh $<TARGET_FILE:myocem-bin>
      ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/paraview-fiber-subset)
  set_tests_properties(paraview/fiber_subset PROPERTIES LABELS paraview PROCESSORS 2 TIMEOUT 600)
else()
  message(WARNING "pvpython not found: the XDMF output test is left out (scripts/install-dependencies.sh installs it)")
endif()

# A real muscle from a surface: scripts/mesh-from-surface with Debian's gmsh
# (installed by scripts/install-dependencies.sh), both MSH formats, simulated.
find_program(GMSH gmsh)
if(GMSH)
  add_test(NAME real_muscle/mesh_from_surface
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/real_muscle/mesh_from_surface_test.sh $<TARGET_FILE:myocem-bin>
      ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/real_muscle)
  set_tests_properties(real_muscle/mesh_from_surface PROPERTIES LABELS real_muscle TIMEOUT 600)
else()
  message(WARNING "gmsh not found: the mesh-from-surface test is left out (scripts/install-dependencies.sh installs it)")
endif()

# The parameter reference under doc/parameters/ is generated from the
# program's own declarations: it must be what the program declares now.
add_test(NAME doc/parameters_up_to_date
  COMMAND ${CMAKE_COMMAND} -DMYOCEM=$<TARGET_FILE:myocem-bin> -DSOURCE=${CMAKE_SOURCE_DIR}
    -DWORK=${CMAKE_CURRENT_BINARY_DIR}/parameter_docs -P ${CMAKE_SOURCE_DIR}/cmake/check_parameter_docs.cmake)
set_tests_properties(doc/parameters_up_to_date PROPERTIES LABELS doc)

# Checkpoint and restart: killed (SIGKILL, SIGTERM) and restarted runs
# reproduce the uninterrupted one, on 1 and 2 ranks.
foreach(ranks 1 2)
  add_test(NAME checkpoint/restart.mpi-${ranks}
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/checkpoint/restart_test.sh $<TARGET_FILE:myocem-bin>
      ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/checkpoint/mpi-${ranks} ${ranks})
  set_tests_properties(checkpoint/restart.mpi-${ranks} PROPERTIES LABELS checkpoint PROCESSORS ${ranks} TIMEOUT 600)
endforeach()
# The same with the iterative 3D solver and geometric multigrid, on 2 ranks.
add_test(NAME checkpoint/restart_multigrid.mpi-2
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/checkpoint/restart_test.sh $<TARGET_FILE:myocem-bin>
    ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/checkpoint/multigrid-mpi-2 2
    ${CMAKE_CURRENT_SOURCE_DIR}/checkpoint/twitch_checkpoints_multigrid.prm)
set_tests_properties(checkpoint/restart_multigrid.mpi-2 PROPERTIES LABELS checkpoint PROCESSORS 2 TIMEOUT 600)
# The same on the fusiform muscle refined as a whole (Laplace fibers, a
# tendon, geometric multigrid on the spindle's levels).
add_test(NAME checkpoint/restart_fusiform_multigrid.mpi-2
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/checkpoint/restart_test.sh $<TARGET_FILE:myocem-bin>
    ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/checkpoint/fusiform-multigrid-mpi-2 2
    ${CMAKE_CURRENT_SOURCE_DIR}/checkpoint/fusiform_checkpoints_multigrid.prm)
set_tests_properties(checkpoint/restart_fusiform_multigrid.mpi-2 PROPERTIES LABELS checkpoint PROCESSORS 2 TIMEOUT 600)
# The fiber study, on 1 and 2 ranks.
foreach(ranks 1 2)
  add_test(NAME checkpoint/fiber_restart.mpi-${ranks}
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/checkpoint/fiber_restart_test.sh $<TARGET_FILE:myocem-bin>
      ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/checkpoint/fibers-mpi-${ranks} ${ranks})
  set_tests_properties(checkpoint/fiber_restart.mpi-${ranks} PROPERTIES LABELS checkpoint PROCESSORS ${ranks} TIMEOUT 600)
endforeach()
# Weak scaling (prm/scaling/weak_N.prm on 1, 2, 4, 8 ranks): the per-rank
# memory and communication stay bounded as the muscle grows.
add_test(NAME scaling/weak_per_rank_costs
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/scaling/weak_scaling_test.sh $<TARGET_FILE:myocem-bin>
    ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/scaling ${MPIEXEC_EXECUTABLE})
set_tests_properties(scaling/weak_per_rank_costs PROPERTIES LABELS scaling PROCESSORS 2 TIMEOUT 600)
# Rank-count independence to 1e-10 of the Laplace-fiber muscle (the
# potential solved and its fibers traced over the ranks) on 1, 3 and 4 ranks.
add_test(NAME scaling/rank_independence
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/scaling/rank_independence_test.sh $<TARGET_FILE:myocem-bin>
    ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/rank_independence ${MPIEXEC_EXECUTABLE})
set_tests_properties(scaling/rank_independence PROPERTIES LABELS scaling PROCESSORS 2 TIMEOUT 600)
# The same for the sequences (force-length, force-velocity), on one rank:
# the per-rank files and the manifest are those tested above.
add_test(NAME checkpoint/sequence_restart
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/checkpoint/sequence_restart_test.sh $<TARGET_FILE:myocem-bin>
    ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/checkpoint/sequence 1)
set_tests_properties(checkpoint/sequence_restart PROPERTIES LABELS checkpoint TIMEOUT 900)

# Short fuzz runs (scripts/fuzz.sh) of the libFuzzer targets (clang,
# AddressSanitizer): the parameter reader, and the CellML reader and code
# generator in an embedded Python interpreter. They build in the same tree,
# so they do not run at the same time.
find_program(CLANGXX clang++)
if(CLANGXX)
  foreach(target parameters cellml)
    add_test(NAME fuzz/${target} COMMAND ${CMAKE_SOURCE_DIR}/scripts/fuzz.sh ${target} 60 ${CMAKE_BINARY_DIR})
    set_tests_properties(fuzz/${target} PROPERTIES LABELS fuzz TIMEOUT 600 RESOURCE_LOCK fuzz_build)
  endforeach()
else()
  message(WARNING "clang++ not found: the fuzz tests are left out (scripts/install-dependencies.sh installs it)")
endif()

# Every parameter entry is read in the file that declares it, so that no
# study declares an entry through a shared function and ignores it.
add_test(NAME parameters/entries_read_where_declared
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/parameters/check_entries_read.py ${CMAKE_SOURCE_DIR})
set_tests_properties(parameters/entries_read_where_declared PROPERTIES LABELS layering)

# The layers include only the layers below them (doc/architecture.md).
add_test(NAME layering/includes
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/layering/check_layers.py ${CMAKE_SOURCE_DIR})
set_tests_properties(layering/includes PROPERTIES LABELS layering)

# The quickstart of the README (prm/quickstart.prm, the coupled twitch on 2
# ranks): it finishes, writes what scripts/quickstart.sh lists, and ParaView
# opens its series.
add_test(NAME quickstart/coupled_twitch
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/quickstart/quickstart_test.sh $<TARGET_FILE:myocem-bin>
    ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/quickstart ${MPIEXEC_EXECUTABLE})
set_tests_properties(quickstart/coupled_twitch PROPERTIES LABELS quickstart PROCESSORS 2 TIMEOUT 600)
