# The `spb` command-line program: one file per subcommand in spb/, dispatched by spb/main.cpp.
file(GLOB SPB_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/spb/*.cpp)
add_executable(spb ${SPB_APP_SOURCES})
target_include_directories(spb PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(spb PRIVATE spb_core spb_hal)
foreach(port spb_port_sim spb_port_linux)
  if(TARGET ${port})
    target_link_libraries(spb PRIVATE ${port})
  endif()
endforeach()
spb_warnings(spb)
install(TARGETS spb RUNTIME DESTINATION bin)
install(FILES ${PROJECT_SOURCE_DIR}/config/prl_plus.dcf DESTINATION share/spb)  # spb run --drive-config
