# The on-target test runner image spb_target_tests.elf (firmware builds only, included from
# port/cortex_m/CMakeLists.txt): every *_target_test.cpp here plus the runner, built for the
# image's scalar with a reduced number of random cases. tests/cross runs it on QEMU.
file(GLOB target_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_target_test.cpp)
spb_add_firmware(spb_target_tests ${CMAKE_CURRENT_SOURCE_DIR}/target_main.cpp ${target_tests})
target_include_directories(spb_target_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(spb_target_tests PRIVATE SPB_TARGET_PROPERTY_CASES=25)
