# Test suite. Tests mirror the source folders; fakes live in fakes/, shared helpers in support/.
# One executable per test file; ctest runs each with a label naming its area (core, hal, port,
# apps, hil, cross, fuzz).
if(CMAKE_CROSSCOMPILING)
  # Debian's libgtest is built for the host only: build GoogleTest with the cross compiler.
  set(BUILD_GMOCK OFF CACHE BOOL "" FORCE)
  set(INSTALL_GTEST OFF CACHE BOOL "" FORCE)
  add_subdirectory(/usr/src/googletest ${PROJECT_BINARY_DIR}/googletest EXCLUDE_FROM_ALL SYSTEM)
else()
  find_package(GTest REQUIRED)
endif()

# The Python that runs the candump checker (tests/hil/check_canopen_candump.py): the
# interpreter itself (its sys.executable), not a launcher on the PATH in front of it. A pyenv
# shim is a bash script that costs about 7 s a start in the emulated test VM, the interpreter
# 0.3 s, and the hil tests run the checker about a dozen times.
find_program(SPB_PYTHON_ON_PATH python3)
set(SPB_PYTHON python3)
if(SPB_PYTHON_ON_PATH)
  execute_process(COMMAND ${SPB_PYTHON_ON_PATH} -c "import sys; print(sys.executable)"
    OUTPUT_VARIABLE python OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE rc ERROR_QUIET)
  if(rc EQUAL 0 AND EXISTS "${python}")
    set(SPB_PYTHON ${python})
  endif()
endif()

add_library(spb_test_support STATIC support/alloc_counter.cpp support/run_command.cpp support/run_report.cpp)
list(JOIN CMAKE_CROSSCOMPILING_EMULATOR " " spb_test_emulator)
target_compile_definitions(spb_test_support PRIVATE SPB_BINARY_DIR="${PROJECT_BINARY_DIR}"
  SPB_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SPB_TEST_EMULATOR="${spb_test_emulator}" SPB_PYTHON="${SPB_PYTHON}")
target_include_directories(spb_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support
  ${CMAKE_CURRENT_SOURCE_DIR})

# One precompiled header of Eigen, GoogleTest and the standard headers the tests use, built
# once and reused by every spb_add_test target (same flags and definitions): each test source
# otherwise parses them again, about 2.3 s CPU of a 25 s sanitizer build of a test source.
set(spb_test_definitions EIGEN_RUNTIME_NO_MALLOC SPB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  SPB_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_library(spb_test_pch OBJECT support/test_pch.cpp)
target_link_libraries(spb_test_pch PRIVATE Eigen3::Eigen GTest::gtest)
target_compile_definitions(spb_test_pch PRIVATE ${spb_test_definitions})
spb_warnings(spb_test_pch)
target_precompile_headers(spb_test_pch PRIVATE <Eigen/Dense> <gtest/gtest.h> <algorithm> <array> <cmath>
  <cstdint> <limits> <random> <string> <vector>)

# spb_add_test(NAME name SOURCES ... [LIBS ...] [LABELS ...] [TIMEOUT s] [ARGS ...])
function(spb_add_test)
  cmake_parse_arguments(T "" "NAME;TIMEOUT" "SOURCES;LIBS;LABELS;ARGS" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} spb_test_support GTest::gtest GTest::gtest_main)
  target_compile_definitions(${T_NAME} PRIVATE ${spb_test_definitions})
  target_precompile_headers(${T_NAME} REUSE_FROM spb_test_pch)
  spb_warnings(${T_NAME})
  add_test(NAME ${T_NAME} COMMAND ${T_NAME} ${T_ARGS})
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  set_tests_properties(${T_NAME} PROPERTIES LABELS "${T_LABELS}" TIMEOUT ${T_TIMEOUT})
  # spb_tests_<label> builds every test of one label as one goal (see spb_release_set).
  foreach(label ${T_LABELS})
    if(NOT TARGET spb_tests_${label})
      add_custom_target(spb_tests_${label})
    endif()
    add_dependencies(spb_tests_${label} ${T_NAME})
  endforeach()
endfunction()

# A Release sub-build (the test spb_release_build, fixture spb_release) of what a sanitizer
# build cannot run at speed: the timed HIL tests (tests/hil) with the `spb` they start, and the
# benchmark, whose --check runs here as bench_check (a dev build leaves the bench out: its
# peers are the slowest sources to compile with sanitizers, and their timing means nothing).
# In the Release tree the sub-build's targets are one aggregate, spb_release_set: with the
# Makefile generator, `cmake --build --target a b c` makes the goals one after the other (the
# top-level Makefile is .NOTPARALLEL), so with one-source test targets only one core worked.
if(NOT CMAKE_BUILD_TYPE STREQUAL "Release" AND NOT CMAKE_CROSSCOMPILING)
  set(SPB_RELEASE_DIR ${PROJECT_BINARY_DIR}/release)
  find_package(benchmark QUIET)
  set(release_bench OFF)
  if(benchmark_FOUND AND NOT SPB_BUILD_BENCH)
    set(release_bench ON)
  endif()
  add_test(NAME spb_release_build
    COMMAND sh -c "${CMAKE_COMMAND} -S ${PROJECT_SOURCE_DIR} -B ${SPB_RELEASE_DIR} -DCMAKE_BUILD_TYPE=Release \
      -DSPB_BUILD_BENCH=${release_bench} >/dev/null && ${CMAKE_COMMAND} --build ${SPB_RELEASE_DIR} -j2 --target spb_release_set")
  set_tests_properties(spb_release_build PROPERTIES LABELS "hil;bench" FIXTURES_SETUP spb_release TIMEOUT 1800
    COST 2000)
  if(release_bench)
    add_test(NAME bench_check COMMAND ${SPB_RELEASE_DIR}/bench/spb_bench --check)
    set_tests_properties(bench_check PROPERTIES LABELS bench TIMEOUT 120 FIXTURES_REQUIRED spb_release)
  endif()
elseif(NOT CMAKE_CROSSCOMPILING AND SPB_BUILD_APPS)
  # tests/hil adds its timed tests.
  add_custom_target(spb_release_set)
  add_dependencies(spb_release_set spb)
  if(SPB_BUILD_BENCH)
    add_dependencies(spb_release_set spb_bench)
  endif()
endif()

foreach(area core hal port apps hil cross fuzz install)
  if(CMAKE_CROSSCOMPILING AND area MATCHES "^(hil|cross|fuzz|install)$")
    message(STATUS "spb: tests/${area} are host-only; skipped when cross-compiling")
    continue()
  endif()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
