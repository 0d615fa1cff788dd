# spb::port_sim: simulated platform (virtual clock, in-process CAN bus, kinematic arm).
file(GLOB_RECURSE SPB_PORT_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/include/*.hpp)
add_library(spb_port_sim STATIC ${SPB_PORT_SIM_SOURCES} ${CMAKE_CURRENT_LIST_FILE})
add_library(spb::port_sim ALIAS spb_port_sim)
set_target_properties(spb_port_sim PROPERTIES EXPORT_NAME port_sim OUTPUT_NAME spb_port_sim LINKER_LANGUAGE CXX)
target_include_directories(spb_port_sim PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(spb_port_sim PUBLIC spb_hal)
spb_shipping_flags(spb_port_sim)
install(TARGETS spb_port_sim EXPORT spbTargets ARCHIVE DESTINATION lib)
install(DIRECTORY include/ DESTINATION include)
