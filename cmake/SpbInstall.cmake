# Installs headers, libraries and a CMake package so consumers write find_package(spb) and link
# spb::core, spb::hal, ... Each subdirectory adds its targets to the export set `spbTargets`.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

install(EXPORT spbTargets NAMESPACE spb:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/spb)
configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/spbConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/spbConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/spb)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/spbConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/spbConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/spbConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/spb)
