# libFuzzer targets, built with clang (the main build may be g++) by a custom command, run for
# SPB_FUZZ_SECONDS (default 5) in ctest under the label "fuzz". Without clang or libFuzzer
# (Debian: clang, libclang-rt-dev) the test reports itself skipped and says why.
set(SPB_FUZZ_SECONDS 5 CACHE STRING "Seconds each fuzz target runs in ctest")
find_program(SPB_FUZZ_CLANGXX NAMES clang++ clang++-16 clang++-15 clang++-14)

set(fuzz_flags -std=c++20 -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all
  -fno-exceptions -fno-rtti)
set(fuzz_ok FALSE)
if(SPB_FUZZ_CLANGXX)
  set(probe ${CMAKE_CURRENT_BINARY_DIR}/probe)
  file(WRITE ${probe}.cpp "#include <cstddef>\n#include <cstdint>\nextern \"C\" int LLVMFuzzerTestOneInput(const std::uint8_t*, std::size_t) { return 0; }\n")
  execute_process(COMMAND ${SPB_FUZZ_CLANGXX} -fsanitize=fuzzer,address ${probe}.cpp -o ${probe}
    RESULT_VARIABLE probe_result OUTPUT_QUIET ERROR_QUIET)
  if(probe_result EQUAL 0)
    set(fuzz_ok TRUE)
  else()
    set(fuzz_why "clang cannot link -fsanitize=fuzzer (install libclang-rt-dev)")
  endif()
else()
  set(fuzz_why "no clang++ found (install clang and libclang-rt-dev)")
endif()

file(GLOB_RECURSE fuzz_headers CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/core/include/*.hpp
  ${PROJECT_SOURCE_DIR}/hal/include/*.hpp ${PROJECT_SOURCE_DIR}/port/linux/include/*.hpp
  ${PROJECT_SOURCE_DIR}/apps/spb/*.hpp)

# spb_add_fuzz(name source library-sources...); a file NAME.dict next to the source, if any, is
# the target's dictionary in ctest.
function(spb_add_fuzz name source)
  if(NOT fuzz_ok)
    add_test(NAME fuzz_${name} COMMAND ${CMAKE_COMMAND} -E echo "fuzz_${name} skipped: ${fuzz_why}")
    set_tests_properties(fuzz_${name} PROPERTIES LABELS fuzz SKIP_REGULAR_EXPRESSION "skipped")
    return()
  endif()
  set(sources ${CMAKE_CURRENT_SOURCE_DIR}/${source})
  foreach(s ${ARGN})
    list(APPEND sources ${PROJECT_SOURCE_DIR}/${s})
  endforeach()
  set(binary ${CMAKE_CURRENT_BINARY_DIR}/${name})
  get_target_property(eigen_include Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
  add_custom_command(OUTPUT ${binary}
    COMMAND ${SPB_FUZZ_CLANGXX} ${fuzz_flags} -I${PROJECT_SOURCE_DIR}/core/include
      -I${PROJECT_SOURCE_DIR}/hal/include -I${PROJECT_SOURCE_DIR}/port/linux/include -I${PROJECT_SOURCE_DIR}/apps
      -isystem ${eigen_include} -DEIGEN_NO_MALLOC
      ${sources} -o ${binary}
    DEPENDS ${sources} ${fuzz_headers}
    COMMENT "Building fuzz target ${name} with clang" VERBATIM)
  add_custom_target(${name} ALL DEPENDS ${binary})
  set(dictionary)
  string(REGEX REPLACE "_fuzz$" "" stem ${name})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${stem}.dict)
    set(dictionary -dict=${CMAKE_CURRENT_SOURCE_DIR}/${stem}.dict)
  endif()
  add_test(NAME fuzz_${name} COMMAND ${binary} -max_total_time=${SPB_FUZZ_SECONDS} -seed=1
    -max_len=512 -print_final_stats=1 ${dictionary})
  set_tests_properties(fuzz_${name} PROPERTIES LABELS fuzz TIMEOUT 120)
endfunction()

spb_add_fuzz(can_wire_fuzz can_wire_fuzz.cpp port/linux/src/can_wire.cpp)
spb_add_fuzz(canopen_master_fuzz canopen_master_fuzz.cpp hal/src/canopen_bus_load.cpp
  hal/src/canopen_cia402.cpp hal/src/canopen_emcy.cpp hal/src/canopen_joint.cpp
  hal/src/canopen_sdo_client.cpp)
spb_add_fuzz(waypoint_csv_fuzz waypoint_csv_fuzz.cpp apps/spb/waypoint_csv.cpp apps/spb/printable.cpp
  apps/spb/strict_number.cpp apps/spb/sampling_grid.cpp core/src/trajectory.cpp core/src/time_parameterization.cpp)
