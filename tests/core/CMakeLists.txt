# Every *_test.cpp here is one test executable labelled "core". Tests with special needs are
# declared explicitly below the loop.
file(GLOB tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(source ${tests})
  get_filename_component(stem ${source} NAME_WE)
  spb_add_test(NAME core_${stem} SOURCES ${source} LIBS spb_core LABELS core)
endforeach()
