# Cross tests (label cross), run from the host build: the Cortex-M images are built with
# toolchain/cortex-m4f.cmake and toolchain/cortex-m7.cmake in sub-builds of this folder and run
# on QEMU (mps2-an386 = Cortex-M4F with float, mps2-an500 = Cortex-M7 with double), with the
# semihosting exit status as the result. Skipped with a message when a tool is missing.
# The aarch64 Linux suite (its own build tree, built and run by scripts/cross-test aarch64) is
# the test cross_aarch64_suite, so that its build shares the CPU with the other tests instead of
# running after them. The COSTs start the long builds first (ctest runs the costliest first
# while it has no timings), all before the hil tests, which run alone.
add_test(NAME cross_aarch64_suite COMMAND ${PROJECT_SOURCE_DIR}/scripts/cross-test aarch64)
set_tests_properties(cross_aarch64_suite PROPERTIES LABELS cross TIMEOUT 3600 COST 1000)

find_program(SPB_ARM_GXX arm-none-eabi-g++)
find_program(SPB_ARM_NM arm-none-eabi-nm)
find_program(SPB_ARM_SIZE arm-none-eabi-size)
find_program(SPB_QEMU_SYSTEM_ARM qemu-system-arm)
foreach(tool SPB_ARM_GXX SPB_ARM_NM SPB_ARM_SIZE SPB_QEMU_SYSTEM_ARM)
  if(NOT ${tool})
    message(STATUS "spb: ${tool} not found (Debian: gcc-arm-none-eabi libstdc++-arm-none-eabi-newlib "
      "qemu-system-arm); Cortex-M cross tests skipped")
    return()
  endif()
endforeach()

set(check ${CMAKE_CURRENT_SOURCE_DIR}/firmware_check.cmake)
# Budgets an image must fit (bytes): code = text + data, RAM = data + bss (stack included).
set(SPB_FIRMWARE_CODE_BUDGET 262144)
set(SPB_FIRMWARE_RAM_BUDGET 262144)
# Instructions per tracking cycle (TrackingCycle::update: clock, sample, FK, Jacobian,
# pseudo-inverse, null space, governor with look-ahead, filter) allowed on each board, per
# scalar; the M7 double figure is the one the README quotes.
set(limits_m4f "float=60000")
set(limits_m7 "double=20000" "float=60000")

foreach(cpu m4f m7)
  if(cpu STREQUAL "m4f")
    set(toolchain cortex-m4f)
    set(machine mps2-an386)
  else()
    set(toolchain cortex-m7)
    set(machine mps2-an500)
  endif()
  set(dir ${CMAKE_CURRENT_BINARY_DIR}/${toolchain})
  set(images ${dir}/port/cortex_m)
  set(common -DMACHINE=${machine} -DQEMU=${SPB_QEMU_SYSTEM_ARM} -DNM=${SPB_ARM_NM}
    -DSIZE=${SPB_ARM_SIZE} -DBUILD_DIR=${dir})

  add_test(NAME cross_${cpu}_build COMMAND ${CMAKE_COMMAND} -DMODE=build
    -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DTOOLCHAIN=${PROJECT_SOURCE_DIR}/toolchain/${toolchain}.cmake
    ${common} -P ${check})
  set_tests_properties(cross_${cpu}_build PROPERTIES FIXTURES_SETUP cross_${cpu} TIMEOUT 3600 COST 500)

  add_test(NAME cross_${cpu}_smoke COMMAND ${CMAKE_COMMAND} -DMODE=run
    -DIMAGE=${images}/spb_smoke.elf ${common} -P ${check})
  add_test(NAME cross_${cpu}_lwa4_demo COMMAND ${CMAKE_COMMAND} -DMODE=run
    -DIMAGE=${images}/spb_lwa4_demo.elf "-DINSTRUCTION_LIMITS=${limits_${cpu}}" ${common} -P ${check})
  add_test(NAME cross_${cpu}_target_tests COMMAND ${CMAKE_COMMAND} -DMODE=run
    -DIMAGE=${dir}/tests/cross/target/spb_target_tests.elf ${common} -P ${check})
  add_test(NAME cross_${cpu}_no_heap_symbols COMMAND ${CMAKE_COMMAND} -DMODE=symbols
    "-DIMAGES=${images}/spb_smoke.elf;${images}/spb_lwa4_demo.elf;${dir}/tests/cross/target/spb_target_tests.elf"
    ${common} -P ${check})
  add_test(NAME cross_${cpu}_size COMMAND ${CMAKE_COMMAND} -DMODE=size
    -DCODE_BUDGET=${SPB_FIRMWARE_CODE_BUDGET} -DRAM_BUDGET=${SPB_FIRMWARE_RAM_BUDGET}
    "-DLIBRARIES=${dir}/core/libspb_core.a;${dir}/hal/libspb_hal.a;${images}/libspb_port_cortex_m.a"
    "-DIMAGES=${images}/spb_smoke.elf;${images}/spb_lwa4_demo.elf;${dir}/tests/cross/target/spb_target_tests.elf"
    ${common} -P ${check})
  # The checks must be able to fail: a reachable newlib allocator fails the link, and operator
  # new in an image fails the symbol check.
  add_test(NAME cross_${cpu}_heap_trap_fails_link COMMAND ${CMAKE_COMMAND} -DMODE=link_fails
    -DTARGET=spb_heap_trap_probe ${common} -P ${check})
  add_test(NAME cross_${cpu}_symbol_check_sees_new COMMAND ${CMAKE_COMMAND} -DMODE=symbols_fail
    -DTARGET=spb_operator_new_probe -DIMAGES=${images}/spb_operator_new_probe.elf ${common} -P ${check})

  set(tests cross_${cpu}_smoke cross_${cpu}_lwa4_demo cross_${cpu}_target_tests
    cross_${cpu}_no_heap_symbols cross_${cpu}_size cross_${cpu}_heap_trap_fails_link
    cross_${cpu}_symbol_check_sees_new)
  set_tests_properties(${tests} PROPERTIES FIXTURES_REQUIRED cross_${cpu} TIMEOUT 300)
  set_tests_properties(cross_${cpu}_build ${tests} PROPERTIES LABELS cross)
endforeach()
