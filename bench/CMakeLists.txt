# One Google Benchmark program per bench/bench_*.cpp file.
file(GLOB bench_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${bench_srcs})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE adequa_harness adequa_algorithms adequa_partitioner
                        benchmark::benchmark)
  target_compile_definitions(${name} PRIVATE ADEQUA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
