# One Google Benchmark program per bench/bench_*.cpp file.
file(GLOB bench_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${bench_srcs})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE adequa_harness adequa_algorithms adequa_partitioner
                        benchmark::benchmark)
  target_compile_definitions(${name} PRIVATE ADEQUA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()

# HOOFR-SLAM's accuracy over rendered worlds (a plain program: it scores runs, it times nothing
# Google Benchmark would repeat).
add_executable(hoofr_worlds ${CMAKE_CURRENT_SOURCE_DIR}/hoofr_worlds.cpp)
target_link_libraries(hoofr_worlds PRIVATE adequa_harness adequa_hoofr CLI11::CLI11)
if(ADEQUA_TESTS)
  # CI's reduced accuracy benchmark: 4 worlds of 300-440 frames, both routes; fails on any false loop
  # closure, t_err above 1 % or another missed target (issue 16).
  add_test(NAME HoofrWorlds.QuickBenchmarkMeetsTheTargets
           COMMAND hoofr_worlds --quick --check --out ${PROJECT_BINARY_DIR}/hoofr-worlds-quick)
  set_tests_properties(HoofrWorlds.QuickBenchmarkMeetsTheTargets PROPERTIES LABELS hoofr TIMEOUT 2400)
endif()

# The sweep at scale (issue 19): plan and collect time of a 10 000-job grid (a plain program).
add_executable(sweep_scale ${CMAKE_CURRENT_SOURCE_DIR}/sweep_scale.cpp)
target_link_libraries(sweep_scale PRIVATE adequa_sweep CLI11::CLI11)
