# myocem: a multiscale chemo-electro-mechanical skeletal muscle simulator on deal.II.
cmake_minimum_required(VERSION 3.13)

find_package(deal.II 9.4 REQUIRED HINTS ${DEAL_II_DIR} $ENV{DEAL_II_DIR})
deal_ii_initialize_cached_variables()

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Debug or Release" FORCE)
endif()

project(myocem VERSION 0.1.0 LANGUAGES CXX C)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

find_package(Python3 REQUIRED COMPONENTS Interpreter)

option(MYOCEM_NATIVE "Optimize for the build machine's processor (-march=native)" ON)

# ---------------------------------------------------------------- cell models
# Every role map in models/ becomes a generated C++ source at build time.
set(MYOCEM_CODEGEN_DIR ${CMAKE_SOURCE_DIR}/source/cell/codegen)
file(GLOB MYOCEM_CODEGEN_SOURCES ${MYOCEM_CODEGEN_DIR}/*.py)
file(GLOB MYOCEM_ROLE_MAPS ${CMAKE_SOURCE_DIR}/models/*.roles)
set(MYOCEM_GENERATED_SOURCES)
foreach(role_map ${MYOCEM_ROLE_MAPS})
  get_filename_component(model_name ${role_map} NAME_WE)
  file(STRINGS ${role_map} model_line REGEX "^model *=")
  string(REGEX REPLACE "^model *= *" "" cellml_file "${model_line}")
  file(STRINGS ${role_map} extension_lines REGEX "^extension *=")
  set(extension_files)
  foreach(line ${extension_lines})
    string(REGEX REPLACE "^extension *= *" "" extension "${line}")
    list(APPEND extension_files ${CMAKE_SOURCE_DIR}/models/${extension})
  endforeach()
  set(generated ${CMAKE_BINARY_DIR}/generated/cell_models/${model_name}.cc)
  add_custom_command(
    OUTPUT ${generated}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/generated/cell_models
    COMMAND ${Python3_EXECUTABLE} ${MYOCEM_CODEGEN_DIR}/cellml_to_cpp.py ${role_map} ${generated}
    DEPENDS ${role_map} ${CMAKE_SOURCE_DIR}/models/${cellml_file} ${extension_files} ${MYOCEM_CODEGEN_SOURCES}
    COMMENT "Generating cell model ${model_name} from CellML"
    VERBATIM)
  list(APPEND MYOCEM_GENERATED_SOURCES ${generated})
endforeach()

# Flags of the cell kernels: vector math needs __FAST_MATH__ (glibc declares
# its libmvec SIMD exp/log/pow only then, and -fno-finite-math-only removes
# it). The checks for NaN and Inf live in other translation units, compiled
# without these flags; -ffast-math is not used at link time, so the
# flush-to-zero start-up code of crtfastmath is not linked in.
set(MYOCEM_KERNEL_FLAGS -O3 -fopenmp-simd -ffast-math)
if(MYOCEM_NATIVE)
  list(APPEND MYOCEM_KERNEL_FLAGS -march=native)
endif()
set_source_files_properties(${MYOCEM_GENERATED_SOURCES} ${CMAKE_SOURCE_DIR}/source/cell/time_integrator.cc
  PROPERTIES COMPILE_OPTIONS "${MYOCEM_KERNEL_FLAGS}")
# The 3D tangent's cell blocks (source/mechanics/quasi_static_assembly.cc):
# dense loops over the u dofs, vectorized by -O3 and the machine's vector
# width; without -ffast-math, so that a NaN of a failed state reaches
# Newton's test (doc/performance.md). Not in Debug builds, which keep the
# file steppable in a debugger (the cell kernels keep their flags there: their
# vector math needs them, and the tests would crawl at -O0).
set(MYOCEM_ASSEMBLY_FLAGS $<$<NOT:$<CONFIG:Debug>>:-O3>)
if(MYOCEM_NATIVE)
  list(APPEND MYOCEM_ASSEMBLY_FLAGS $<$<NOT:$<CONFIG:Debug>>:-march=native>)
endif()
set_source_files_properties(${CMAKE_SOURCE_DIR}/source/mechanics/quasi_static_assembly.cc
  PROPERTIES COMPILE_OPTIONS "${MYOCEM_ASSEMBLY_FLAGS}")
# The same for the multigrid's float block products, whose loop over the
# four rows of a block's columns is an OpenMP SIMD loop
# (source/mechanics/node_block_matrix.cc).
set_source_files_properties(${CMAKE_SOURCE_DIR}/source/mechanics/node_block_matrix.cc
  PROPERTIES COMPILE_OPTIONS "-fopenmp-simd;${MYOCEM_ASSEMBLY_FLAGS}")

# -------------------------------------------------------------------- library
file(GLOB_RECURSE MYOCEM_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_SOURCE_DIR}/source/base/*.cc
  ${CMAKE_SOURCE_DIR}/source/cell/*.cc
  ${CMAKE_SOURCE_DIR}/source/fibers/*.cc
  ${CMAKE_SOURCE_DIR}/source/mechanics/*.cc
  ${CMAKE_SOURCE_DIR}/source/coupling/*.cc
  ${CMAKE_SOURCE_DIR}/source/emg/*.cc
  ${CMAKE_SOURCE_DIR}/source/studies/*.cc
  ${CMAKE_SOURCE_DIR}/source/io/*.cc
  ${CMAKE_SOURCE_DIR}/source/app/*.cc)
# main.cc is the executable's alone; the rest of app/ (the command line and
# the run of a study) is in the library for the tests and the fuzzers.
list(FILTER MYOCEM_SOURCES EXCLUDE REGEX "/source/app/main\\.cc$")
add_library(myocem SHARED ${MYOCEM_SOURCES} ${MYOCEM_GENERATED_SOURCES})
target_include_directories(myocem PUBLIC ${CMAKE_SOURCE_DIR}/include)
deal_ii_setup_target(myocem)
target_link_libraries(myocem sundials_cvode sundials_nvecserial sundials_sunlinsoldense
  sundials_sunmatrixdense ${CMAKE_DL_LIBS})
set_target_properties(myocem PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON)

add_executable(myocem-bin ${CMAKE_SOURCE_DIR}/source/app/main.cc)
set_target_properties(myocem-bin PROPERTIES OUTPUT_NAME myocem CXX_STANDARD 17
  RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
deal_ii_setup_target(myocem-bin)
target_link_libraries(myocem-bin myocem)

# ---------------------------------------------------------- tests, benchmarks
enable_testing()
add_subdirectory(tests)
add_subdirectory(benchmarks)
