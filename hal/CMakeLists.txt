# spb::hal: hardware interfaces (clock, CAN bus, joint drives) and the protocols that sit only
# on them (CANopen master, CiA 402).
file(GLOB_RECURSE SPB_HAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/include/*.hpp)
add_library(spb_hal STATIC ${SPB_HAL_SOURCES} ${CMAKE_CURRENT_LIST_FILE})
add_library(spb::hal ALIAS spb_hal)
set_target_properties(spb_hal PROPERTIES EXPORT_NAME hal OUTPUT_NAME spb_hal LINKER_LANGUAGE CXX)
target_include_directories(spb_hal PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(spb_hal PUBLIC spb_core)
spb_shipping_flags(spb_hal)
if(NOT SPB_FIRMWARE)
  install(TARGETS spb_hal EXPORT spbTargets ARCHIVE DESTINATION lib)
  install(DIRECTORY include/ DESTINATION include)
endif()
