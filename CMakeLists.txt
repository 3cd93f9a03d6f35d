cmake_minimum_required(VERSION 3.25)
project(adequa VERSION 0.1.0 LANGUAGES C CXX)

# Adequa: one build. Each subfolder of harness/, algorithms/ and partitioner/ is a library
# (adequa_<folder>), its sources found by glob so that folders grow without touching this file.

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
  set(CMAKE_C_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

option(ADEQUA_WERROR "Treat warnings as errors (on in CI)" OFF)
option(ADEQUA_OPENCL "Build the OpenCL unit" ON)
option(ADEQUA_TESTS "Build the tests" ON)
option(ADEQUA_BENCH "Build the benchmarks" ON)
option(ADEQUA_FUZZ "Build the libFuzzer targets (clang)" OFF)
option(ADEQUA_FOUNDATION_ONLY "Build only the harness, the synthetic workload and their command (engine work)" OFF)
set(ADEQUA_SANITIZE "" CACHE STRING "Sanitizers, e.g. address,undefined or thread")

add_compile_options(-Wall -Wextra -Wpedantic -Wno-missing-field-initializers)
if(ADEQUA_WERROR)
  add_compile_options(-Werror)
endif()
if(ADEQUA_SANITIZE)
  add_compile_options(-fsanitize=${ADEQUA_SANITIZE} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${ADEQUA_SANITIZE})
endif()
# RelWithDebInfo keeps -O2 and symbols (callgrind attribution needs the symbols).

find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(fmt REQUIRED)
find_package(CLI11 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs features2d calib3d)
find_package(OpenCV REQUIRED COMPONENTS videoio)  # only for the videoio module below
find_package(Boost 1.74 REQUIRED)
find_package(Ceres REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(NLOPT REQUIRED IMPORTED_TARGET nlopt)
find_library(GLPK_LIBRARY glpk REQUIRED)
find_path(GLPK_INCLUDE_DIR glpk.h REQUIRED)
add_library(glpk::glpk UNKNOWN IMPORTED)
set_target_properties(glpk::glpk PROPERTIES IMPORTED_LOCATION ${GLPK_LIBRARY}
                      INTERFACE_INCLUDE_DIRECTORIES ${GLPK_INCLUDE_DIR})
if(ADEQUA_OPENCL)
  find_package(OpenCL REQUIRED)
endif()
find_path(VALGRIND_INCLUDE_DIR valgrind/callgrind.h)

# adequa_folder_library(NAME DIR [DEPS ...]): a static library of every .cpp under DIR (except
# harness/data/videoio/, a run-time module of its own).
function(adequa_folder_library name dir)
  file(GLOB_RECURSE srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*.cpp)
  list(FILTER srcs EXCLUDE REGEX "/harness/data/videoio/")
  if(srcs)
    add_library(${name} STATIC ${srcs})
  else()
    add_library(${name} INTERFACE)
  endif()
  get_target_property(type ${name} TYPE)
  if(type STREQUAL "INTERFACE_LIBRARY")
    target_include_directories(${name} INTERFACE ${PROJECT_SOURCE_DIR})
    target_link_libraries(${name} INTERFACE ${ARGN})
  else()
    target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR})
    target_link_libraries(${name} PUBLIC ${ARGN})
  endif()
endfunction()

# adequa_link(TARGET DEPS...): PUBLIC for a compiled library, INTERFACE while a folder is empty.
function(adequa_link name)
  get_target_property(type ${name} TYPE)
  if(type STREQUAL "INTERFACE_LIBRARY")
    target_link_libraries(${name} INTERFACE ${ARGN})
  else()
    target_link_libraries(${name} PUBLIC ${ARGN})
  endif()
endfunction()

set(ADEQUA_BASE_DEPS nlohmann_json::nlohmann_json fmt::fmt Eigen3::Eigen Threads::Threads)

# harness/ — the engine every algorithm runs on (knows nothing of SLAM)
adequa_folder_library(adequa_util harness/util ${ADEQUA_BASE_DEPS})
target_compile_definitions(adequa_util PRIVATE ADEQUA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
adequa_folder_library(adequa_graph harness/graph adequa_util)
adequa_folder_library(adequa_model harness/model adequa_graph)
adequa_folder_library(adequa_units harness/units adequa_model)
if(ADEQUA_OPENCL)
  adequa_link(adequa_units OpenCL::OpenCL)
  target_compile_definitions(adequa_units PUBLIC ADEQUA_HAVE_OPENCL=1 CL_TARGET_OPENCL_VERSION=120)
endif()
adequa_folder_library(adequa_exec harness/exec adequa_units)
adequa_folder_library(adequa_data harness/data adequa_util opencv_core opencv_imgproc opencv_imgcodecs opencv_features2d opencv_calib3d ${CMAKE_DL_LIBS})
# Video decoding as a module loaded at run time (harness/data/video_source.hpp says why).
add_library(adequa_videoio MODULE harness/data/videoio/videoio_module.cpp)
target_include_directories(adequa_videoio PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(adequa_videoio PRIVATE opencv_videoio opencv_core)
set_target_properties(adequa_videoio PROPERTIES PREFIX "lib" LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
target_compile_definitions(adequa_data PRIVATE ADEQUA_VIDEOIO_MODULE="$<TARGET_FILE:adequa_videoio>")
add_dependencies(adequa_data adequa_videoio)
adequa_folder_library(adequa_eval harness/eval adequa_data)
add_library(adequa_harness INTERFACE)
target_link_libraries(adequa_harness INTERFACE adequa_exec adequa_data adequa_eval)

# algorithms/
adequa_folder_library(adequa_synth algorithms/synth adequa_exec)
adequa_folder_library(adequa_ratslam algorithms/ratslam adequa_exec adequa_data adequa_eval)
adequa_folder_library(adequa_hoofr algorithms/hoofr adequa_exec adequa_data adequa_eval Ceres::ceres)
# Descriptor matching is Hamming distances (popcount of 256 bits). Without -mpopcnt, x86-64's
# baseline ISA turns every __builtin_popcountll into a call to libgcc's software __popcountdi2: 17 %
# of all instructions of a HOOFR-SLAM run measured under callgrind. Every x86-64 CPU since 2008 has
# POPCNT; -DADEQUA_POPCNT=OFF builds for an older one (aarch64, the Jetson, has it natively).
option(ADEQUA_POPCNT "Use the POPCNT instruction for HOOFR-SLAM's Hamming distances on x86-64" ON)
if(ADEQUA_POPCNT AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  target_compile_options(adequa_hoofr PRIVATE -mpopcnt)
endif()
add_library(adequa_algorithms INTERFACE)
target_link_libraries(adequa_algorithms INTERFACE adequa_synth adequa_ratslam adequa_hoofr)

# partitioner/ — reads files, never runs code
adequa_folder_library(adequa_callgrind partitioner/callgrind adequa_model)
adequa_folder_library(adequa_cost partitioner/cost adequa_model PkgConfig::NLOPT)
adequa_folder_library(adequa_schedule partitioner/schedule adequa_cost)
adequa_folder_library(adequa_solve partitioner/solve adequa_schedule glpk::glpk PkgConfig::NLOPT Boost::headers)
add_library(adequa_partitioner INTERFACE)
target_link_libraries(adequa_partitioner INTERFACE adequa_callgrind adequa_cost adequa_schedule adequa_solve)

# harness/report — the paper's tables, figures and the reproduce pipeline, from run records and
# profiles; it runs algorithms only through the registry, by name, so it knows nothing of SLAM.
adequa_folder_library(adequa_report harness/report adequa_exec adequa_data adequa_eval adequa_partitioner)
# harness/sweep — grids of jobs run here or as Slurm job arrays, merged back (issue 19)
adequa_folder_library(adequa_sweep harness/sweep adequa_report adequa_synth)

# the command: every harness/cli/*.cpp registers its own subcommands
file(GLOB ADEQUA_CLI_SRCS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/harness/cli/*.cpp)
if(ADEQUA_FOUNDATION_ONLY)
  list(FILTER ADEQUA_CLI_SRCS INCLUDE REGEX "/(main|common|cmd_graph|cmd_run|cmd_units|alg_synth)\\.cpp$")
  add_executable(adequa ${ADEQUA_CLI_SRCS})
  target_link_libraries(adequa PRIVATE adequa_exec adequa_synth CLI11::CLI11)
else()
  add_executable(adequa ${ADEQUA_CLI_SRCS})
  target_link_libraries(adequa PRIVATE adequa_harness adequa_algorithms adequa_partitioner adequa_report adequa_sweep CLI11::CLI11)
endif()
if(VALGRIND_INCLUDE_DIR)
  target_include_directories(adequa PRIVATE ${VALGRIND_INCLUDE_DIR})
  target_compile_definitions(adequa PRIVATE ADEQUA_HAVE_VALGRIND=1)
endif()

if(ADEQUA_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(ADEQUA_FUZZ)
  add_subdirectory(fuzz)
endif()
if(ADEQUA_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
