find_package(benchmark REQUIRED)
file(GLOB benchmark_sources ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
foreach(source ${benchmark_sources})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  deal_ii_setup_target(${name})
  target_link_libraries(${name} myocem benchmark::benchmark)
  set_target_properties(${name} PROPERTIES CXX_STANDARD 17 RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
endforeach()
# The cell kernel benchmark's own loops (the Vm-table lever) are built as
# the generated kernels are, so that they compare with them.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/cell_kernel_benchmark.cc
  PROPERTIES COMPILE_OPTIONS "${MYOCEM_KERNEL_FLAGS}")
