# Every *_test.cpp here is one test executable labelled "core". Tests with special needs are
# declared explicitly below the loop.
file(GLOB tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(source ${tests})
  get_filename_component(stem ${source} NAME_WE)
  spb_add_test(NAME core_${stem} SOURCES ${source} LIBS spb_core LABELS core)
endforeach()
# The executive and safe-stop tests run on port/sim's virtual clock.
foreach(stem cyclic_executive_test safe_stop_test)
  if(TARGET core_${stem})
    target_link_libraries(core_${stem} PRIVATE spb_port_sim)
  endif()
endforeach()
# The retiming test reads examples/fig5.csv.
if(TARGET core_joint_retiming_test)
  target_compile_definitions(core_joint_retiming_test PRIVATE SPB_EXAMPLES_DIR="${PROJECT_SOURCE_DIR}/examples")
endif()
