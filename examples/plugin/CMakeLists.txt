# An example of extending myocem without touching its sources: a shared
# library with a material and a study that register themselves when myocem
# loads it (`set Additional shared libraries = libmyocem_example_plugin.so`).
#
#   cmake -S examples/plugin -B build-plugin -DMYOCEM_SOURCE_DIR=$PWD -DMYOCEM_BUILD_DIR=$PWD/build
#   cmake --build build-plugin
#   build/bin/myocem examples/plugin/neo_hookean_stretch.prm
cmake_minimum_required(VERSION 3.13)
find_package(deal.II 9.4 REQUIRED HINTS ${DEAL_II_DIR} $ENV{DEAL_II_DIR})
deal_ii_initialize_cached_variables()
project(myocem_example_plugin CXX)

set(MYOCEM_SOURCE_DIR "" CACHE PATH "myocem's source tree (its include/)")
set(MYOCEM_BUILD_DIR "" CACHE PATH "myocem's build tree (its libmyocem.so)")
find_library(MYOCEM_LIBRARY myocem HINTS ${MYOCEM_BUILD_DIR} REQUIRED)

add_library(myocem_example_plugin SHARED neo_hookean_material.cc material_table_study.cc)
deal_ii_setup_target(myocem_example_plugin)
target_include_directories(myocem_example_plugin PRIVATE ${MYOCEM_SOURCE_DIR}/include)
target_link_libraries(myocem_example_plugin ${MYOCEM_LIBRARY})
set_target_properties(myocem_example_plugin PROPERTIES CXX_STANDARD 17)
