# Hardware-in-the-loop tests on a real Linux CAN stack: each *_test.cpp is one binary that
# ctest runs through scripts/vm/hil-run (inside the QEMU test VM, one boot per binary, unless
# the host kernel has vcan0 up). Label "hil". Exit status 77 (VM unavailable) is a skip.
# The VM has vcan0, vcan1 and two emulated SJA1000 controllers (kvaser_pci) on one bus, can0
# and can1, and 2 CPUs so a sender can outrun the emulated controller (transmit-full tests).
file(GLOB tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(source ${tests})
  get_filename_component(stem ${source} NAME_WE)
  set(name hil_${stem})
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE spb_port_linux spb_test_support GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE SPB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    SPB_BINARY_DIR="${PROJECT_BINARY_DIR}")
  spb_warnings(${name})
  add_test(NAME ${name}
    COMMAND ${PROJECT_SOURCE_DIR}/scripts/vm/hil-run --vcans 2 --can-controllers 2 --smp 2 --timeout 900
      -- $<TARGET_FILE:${name}>)
  set_tests_properties(${name} PROPERTIES LABELS hil TIMEOUT 1000 SKIP_RETURN_CODE 77
    RESOURCE_LOCK spb_vm)
endforeach()
