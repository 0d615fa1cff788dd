# Microbenchmarks (Google Benchmark). Optional: skipped with a message when it is not installed.
# Orocos KDL is optional too: without it the bench builds and runs with no KDL peer rows.
find_package(benchmark QUIET)
if(NOT benchmark_FOUND)
  message(STATUS "spb: Google Benchmark not found (Debian: libbenchmark-dev); benchmarks skipped")
  return()
endif()

find_package(orocos_kdl CONFIG QUIET)
file(GLOB SPB_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(NOT orocos_kdl_FOUND)
  message(STATUS "spb: Orocos KDL not found (Debian: liborocos-kdl-dev); bench has no KDL peer rows")
  list(REMOVE_ITEM SPB_BENCH_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/peer_kdl.cpp)
endif()

# The allocation counter of the no-heap tests counts the peers' allocations per call.
add_executable(spb_bench ${SPB_BENCH_SOURCES} ${PROJECT_SOURCE_DIR}/tests/support/alloc_counter.cpp)
target_include_directories(spb_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
target_link_libraries(spb_bench PRIVATE spb_core benchmark::benchmark)
string(TOUPPER "${CMAKE_BUILD_TYPE}" spb_bench_config)
string(STRIP "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${spb_bench_config}}" spb_bench_flags)
target_compile_definitions(spb_bench PRIVATE SPB_BENCH_CXX_FLAGS="${spb_bench_flags}")
if(orocos_kdl_FOUND)
  target_include_directories(spb_bench SYSTEM PRIVATE ${orocos_kdl_INCLUDE_DIRS})
  target_link_libraries(spb_bench PRIVATE ${orocos_kdl_LIBRARIES})
  target_compile_definitions(spb_bench PRIVATE SPB_BENCH_HAVE_KDL)
endif()
spb_warnings(spb_bench)

# ctest: every row runs once around its inputs, results are checked, spb rows must not
# allocate. Fast; no timing. (enable_testing here: the top level enables it after bench/.)
if(SPB_BUILD_TESTS)
  enable_testing()
  add_test(NAME bench_check COMMAND spb_bench --check)
  set_tests_properties(bench_check PROPERTIES LABELS bench TIMEOUT 120)
endif()
