# Hardware-in-the-loop tests on a real Linux CAN stack: each *_test.cpp is one binary that
# ctest runs through scripts/vm/hil-run (inside the QEMU test VM, one boot per binary, unless
# the host kernel has vcan0 up). Label "hil". Exit status 77 (VM unavailable) is a skip.
# The VM has vcan0, vcan1 and two emulated SJA1000 controllers (kvaser_pci) on one bus, can0
# and can1, and 2 CPUs so a sender can outrun the emulated controller (transmit-full tests).
# The tests run alone (RUN_SERIAL): the VM's emulated CPUs need the host's cores. The candump
# checker runs on the host (run-in-vm --host-run): its Python takes 16 times as long in the VM.
#
# The timed tests (a 1 kHz CANopen master, `spb run` and `spb virtual-arm`) must keep their
# rate on the emulated CPUs, which an ASan build cannot (about 1 ms per control cycle under
# QEMU without KVM). Outside a Release build they are therefore built, with the `spb` they
# start, in the Release sub-build of tests/CMakeLists.txt (fixture spb_release) and run from
# there.
#
# canopen_peer_test checks spb against an independent CiA 301 stack (npm canopen, tests/hil/peer):
# hil_can_pipe is that peer's CAN channel, and tests/hil/peer/with-peer installs the pinned npm
# packages into the build tree (peer-cache) on the host before the VM boots (77 = skip when it
# cannot). It starts `spb virtual-arm` too, so it is timed.
set(timed canopen_master_test run_canopen_test canopen_cli_test canopen_peer_test)
add_executable(hil_can_pipe peer/can_pipe.cpp)
spb_warnings(hil_can_pipe)
file(GLOB tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(source ${tests})
  get_filename_component(stem ${source} NAME_WE)
  set(name hil_${stem})
  set(build_dir ${PROJECT_BINARY_DIR})
  if(stem IN_LIST timed AND NOT CMAKE_BUILD_TYPE STREQUAL "Release")
    set(build_dir ${SPB_RELEASE_DIR})
    set(binary ${SPB_RELEASE_DIR}/tests/hil/${name})
  else()
    add_executable(${name} ${source})
    target_link_libraries(${name} PRIVATE spb_port_linux spb_test_support GTest::gtest GTest::gtest_main)
    target_compile_definitions(${name} PRIVATE SPB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
      SPB_BINARY_DIR="${PROJECT_BINARY_DIR}")
    spb_warnings(${name})
    set(binary $<TARGET_FILE:${name}>)
    if(stem IN_LIST timed AND TARGET spb_release_set)
      add_dependencies(spb_release_set ${name})
    endif()
    if(stem STREQUAL canopen_peer_test)
      add_dependencies(${name} hil_can_pipe)
      target_compile_definitions(${name} PRIVATE SPB_CAN_PIPE="$<TARGET_FILE:hil_can_pipe>"
        SPB_PEER_MODULES="${PROJECT_BINARY_DIR}/tests/hil/peer-cache/node_modules")
    endif()
  endif()
  set(launcher)
  if(stem STREQUAL canopen_peer_test)
    set(launcher ${PROJECT_SOURCE_DIR}/tests/hil/peer/with-peer ${build_dir}/tests/hil/peer-cache --)
  endif()
  add_test(NAME ${name}
    COMMAND ${launcher} ${PROJECT_SOURCE_DIR}/scripts/vm/hil-run --vcans 2 --can-controllers 2 --smp 2 --timeout 900 --host-run
      -- ${binary})
  set_tests_properties(${name} PROPERTIES LABELS hil TIMEOUT 1000 SKIP_RETURN_CODE 77
    RESOURCE_LOCK spb_vm RUN_SERIAL TRUE)
  if(stem IN_LIST timed AND NOT CMAKE_BUILD_TYPE STREQUAL "Release")
    set_tests_properties(${name} PROPERTIES FIXTURES_REQUIRED spb_release)
  endif()
endforeach()
