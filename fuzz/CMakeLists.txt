# libFuzzer targets, built with clang against a built myocem (run by
# scripts/fuzz.sh):
#   cmake -S fuzz -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ -DMYOCEM_SOURCE_DIR=$PWD -DMYOCEM_BUILD_DIR=$PWD/build
cmake_minimum_required(VERSION 3.13)
find_package(deal.II 9.4 REQUIRED HINTS ${DEAL_II_DIR} $ENV{DEAL_II_DIR})
set(CMAKE_CXX_COMPILER_INIT clang++)
project(myocem_fuzzers CXX)
set(MYOCEM_SOURCE_DIR "" CACHE PATH "myocem's source tree")
set(MYOCEM_BUILD_DIR "" CACHE PATH "myocem's build tree (its libmyocem.so)")
find_library(MYOCEM_LIBRARY myocem HINTS ${MYOCEM_BUILD_DIR} REQUIRED)
add_executable(parameter_file_fuzzer parameter_file_fuzzer.cc ${MYOCEM_SOURCE_DIR}/source/base/parameter_file.cc)
deal_ii_setup_target(parameter_file_fuzzer)
target_include_directories(parameter_file_fuzzer PRIVATE ${MYOCEM_SOURCE_DIR}/include)
target_link_libraries(parameter_file_fuzzer ${MYOCEM_LIBRARY})
target_compile_options(parameter_file_fuzzer PRIVATE -fsanitize=fuzzer,address -O1 -g)
target_link_options(parameter_file_fuzzer PRIVATE -fsanitize=fuzzer,address)
set_target_properties(parameter_file_fuzzer PROPERTIES CXX_STANDARD 17)

# The CellML reader and generator (Python) in an embedded interpreter whose
# line coverage goes to libFuzzer (cellml_fuzzer.cc); it links libpython.
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Embed)
add_executable(cellml_fuzzer cellml_fuzzer.cc)
target_compile_definitions(cellml_fuzzer PRIVATE MYOCEM_SOURCE_DIR="${MYOCEM_SOURCE_DIR}")
target_link_libraries(cellml_fuzzer Python3::Python)
target_compile_options(cellml_fuzzer PRIVATE -fsanitize=fuzzer,address -O1 -g)
target_link_options(cellml_fuzzer PRIVATE -fsanitize=fuzzer,address)
