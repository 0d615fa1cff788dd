# spb::port_linux: Linux platform (POSIX clock, RT thread setup, SocketCAN, telemetry writer).
file(GLOB_RECURSE SPB_PORT_LINUX_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/include/*.hpp)
add_library(spb_port_linux STATIC ${SPB_PORT_LINUX_SOURCES} ${CMAKE_CURRENT_LIST_FILE})
add_library(spb::port_linux ALIAS spb_port_linux)
set_target_properties(spb_port_linux PROPERTIES EXPORT_NAME port_linux OUTPUT_NAME spb_port_linux LINKER_LANGUAGE CXX)
target_include_directories(spb_port_linux PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(spb_port_linux PUBLIC spb_hal)
spb_shipping_flags(spb_port_linux)
install(TARGETS spb_port_linux EXPORT spbTargets ARCHIVE DESTINATION lib)
install(DIRECTORY include/ DESTINATION include)
find_package(Threads REQUIRED)
target_link_libraries(spb_port_linux PUBLIC Threads::Threads)
