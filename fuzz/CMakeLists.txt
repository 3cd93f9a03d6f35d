# libFuzzer targets (clang only): one program per fuzz/fuzz_<name>.cpp, linked with the libraries
# named in FUZZ_LIBS_<name> below, everything built with -fsanitize=fuzzer-no-link,address,undefined.
# Run one with scripts/fuzz NAME SECONDS (seed corpus: fuzz/corpus/<name>/).
set(FUZZ_LIBS_graph adequa_graph)
set(FUZZ_LIBS_platform adequa_model)
set(FUZZ_LIBS_profile adequa_model)
set(FUZZ_LIBS_mapping adequa_model)
file(GLOB fuzz_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(src ${fuzz_srcs})
  get_filename_component(stem ${src} NAME_WE)
  string(REPLACE "fuzz_" "" name ${stem})
  add_executable(${stem} ${src})
  if(NOT DEFINED FUZZ_LIBS_${name})
    set(FUZZ_LIBS_${name} adequa_harness adequa_partitioner adequa_algorithms)
  endif()
  target_link_libraries(${stem} PRIVATE ${FUZZ_LIBS_${name}})
  target_link_options(${stem} PRIVATE -fsanitize=fuzzer)
endforeach()
