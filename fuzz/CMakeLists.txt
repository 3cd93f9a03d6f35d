# libFuzzer targets (clang only): one program per fuzz/fuzz_<name>.cpp, linked with the libraries
# named in FUZZ_LIBS_<name> below, everything built with -fsanitize=fuzzer-no-link,address,undefined.
# Run one with scripts/fuzz NAME SECONDS (seed corpus: fuzz/corpus/<name>/).
set(FUZZ_LIBS_graph adequa_graph)
set(FUZZ_LIBS_platform adequa_model)
set(FUZZ_LIBS_json adequa_model)
set(FUZZ_LIBS_profile adequa_model)
set(FUZZ_LIBS_mapping adequa_model)
set(FUZZ_LIBS_callgrind adequa_callgrind)
set(FUZZ_LIBS_kitti_calib fuzz_data_readers)
set(FUZZ_LIBS_kitti_times fuzz_data_readers)
set(FUZZ_LIBS_kitti_poses fuzz_data_readers)
set(FUZZ_LIBS_odometry_csv fuzz_data_readers)
set(FUZZ_LIBS_stg adequa_cost)
set(FUZZ_LIBS_ratslam_preset fuzz_ratslam_params)

# The readers under test, compiled on their own: adequa_data also holds the renderer and
# adequa_ratslam the whole algorithm, which a fuzzer of a text reader does not need (and a
# sanitizer build of them costs minutes). Same sources, same flags as the libraries.
add_library(fuzz_data_readers STATIC ${PROJECT_SOURCE_DIR}/harness/data/io.cpp ${PROJECT_SOURCE_DIR}/harness/data/readers.cpp
            ${PROJECT_SOURCE_DIR}/harness/data/video_source.cpp)
target_link_libraries(fuzz_data_readers PUBLIC adequa_util opencv_core opencv_imgproc opencv_imgcodecs ${CMAKE_DL_LIBS})
target_compile_definitions(fuzz_data_readers PRIVATE ADEQUA_VIDEOIO_MODULE="$<TARGET_FILE:adequa_videoio>")
add_library(fuzz_ratslam_params STATIC ${PROJECT_SOURCE_DIR}/algorithms/ratslam/params.cpp)
target_link_libraries(fuzz_ratslam_params PUBLIC adequa_util)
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

# ctest -L fuzz: every target replays its seed corpus and the inputs that once crashed it
# (fuzz/regressions/<name>/) — the regression tests of the fuzzers, seconds in all.
if(ADEQUA_TESTS)
  foreach(src ${fuzz_srcs})
    get_filename_component(stem ${src} NAME_WE)
    string(REPLACE "fuzz_" "" name ${stem})
    set(dirs ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
      list(APPEND dirs ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
    endif()
    add_test(NAME fuzz_replay_${name} COMMAND ${stem} -runs=0 ${dirs})
    set_tests_properties(fuzz_replay_${name} PROPERTIES LABELS fuzz
                         ENVIRONMENT "UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1")
  endforeach()
endif()
