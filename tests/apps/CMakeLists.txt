# Every *_test.cpp here is one test executable labelled "apps". Tests with special needs are
# declared explicitly below the loop.
file(GLOB tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(source ${tests})
  get_filename_component(stem ${source} NAME_WE)
  spb_add_test(NAME apps_${stem} SOURCES ${source} LIBS spb_hal spb_port_sim spb_port_linux LABELS apps)
endforeach()

# The spb program's helpers, compiled in (the program itself is an executable, not a library).
spb_add_test(NAME apps_cli_helpers_test SOURCES cli_helpers_tests.cpp ${PROJECT_SOURCE_DIR}/apps/spb/printable.cpp
  ${PROJECT_SOURCE_DIR}/apps/spb/strict_number.cpp ${PROJECT_SOURCE_DIR}/apps/spb/gnuplot.cpp LIBS spb_core LABELS apps)
target_include_directories(apps_cli_helpers_test PRIVATE ${PROJECT_SOURCE_DIR}/apps)
spb_add_test(NAME apps_canopen_values_test SOURCES canopen_values_tests.cpp
  ${PROJECT_SOURCE_DIR}/apps/spb/canopen_values.cpp ${PROJECT_SOURCE_DIR}/apps/spb/printable.cpp
  ${PROJECT_SOURCE_DIR}/apps/spb/strict_number.cpp LIBS spb_hal LABELS apps)
target_include_directories(apps_canopen_values_test PRIVATE ${PROJECT_SOURCE_DIR}/apps)
