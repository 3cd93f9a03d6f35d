# One GoogleTest binary per folder of tests/ (tests/graph -> test_graph), so that the folders,
# each mirroring the source folder it tests, build and fail independently. A folder may list the
# libraries it needs in link.txt (one per line, "adequa" for tests that run the command);
# without it, a test binary links everything and depends on the command.
find_package(GTest REQUIRED)
include(GoogleTest)

file(GLOB test_dirs LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir ${test_dirs})
  if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${dir})
    file(GLOB_RECURSE srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*.cpp)
    if(srcs)
      set(target test_${dir})
      add_executable(${target} ${srcs})
      set(libs adequa_harness adequa_algorithms adequa_partitioner adequa)
      if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/link.txt)
        set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/link.txt)
        file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/link.txt libs REGEX "^[A-Za-z_0-9:]+$")
      endif()
      set(link_libs ${libs})
      list(REMOVE_ITEM link_libs adequa)
      target_link_libraries(${target} PRIVATE ${link_libs} GTest::gtest GTest::gtest_main GTest::gmock)
      target_compile_definitions(${target} PRIVATE
        ADEQUA_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
        ADEQUA_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data")
      if("adequa" IN_LIST libs)
        add_dependencies(${target} adequa)
        target_compile_definitions(${target} PRIVATE ADEQUA_BINARY="$<TARGET_FILE:adequa>")
      endif()
      gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${dir}
                           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
    endif()
  endif()
endforeach()
