# spb::core: platform-free math and control. Header-only templates plus a static library with
# the common instantiations (double and float) compiled with the shipping flags.
file(GLOB_RECURSE SPB_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/include/*.hpp)
add_library(spb_core STATIC ${SPB_CORE_SOURCES} ${CMAKE_CURRENT_LIST_FILE})
add_library(spb::core ALIAS spb_core)
set_target_properties(spb_core PROPERTIES EXPORT_NAME core OUTPUT_NAME spb_core LINKER_LANGUAGE CXX)
target_include_directories(spb_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(spb_core PUBLIC Eigen3::Eigen)
target_compile_features(spb_core PUBLIC cxx_std_20)
spb_shipping_flags(spb_core)
if(NOT SPB_FIRMWARE)
  install(TARGETS spb_core EXPORT spbTargets ARCHIVE DESTINATION lib)
  install(DIRECTORY include/ DESTINATION include)
endif()
