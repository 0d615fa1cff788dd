# spb::port_cortex_m: bare-metal Cortex-M platform (startup, SysTick clock, semihosting, text
# formatting) and the firmware images built on it. Configured only with a toolchain from
# toolchain/cortex-m*.cmake (SPB_FIRMWARE=ON).
file(GLOB SPB_PORT_CORTEX_M_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/include/*.hpp)
list(FILTER SPB_PORT_CORTEX_M_SOURCES EXCLUDE REGEX "/heap_trap\\.cpp$")
add_library(spb_port_cortex_m STATIC ${SPB_PORT_CORTEX_M_SOURCES} ${CMAKE_CURRENT_LIST_FILE})
add_library(spb::port_cortex_m ALIAS spb_port_cortex_m)
target_include_directories(spb_port_cortex_m PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(spb_port_cortex_m PUBLIC spb_hal)
spb_shipping_flags(spb_port_cortex_m)
set(SPB_CORTEX_M_LINKER_SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/cortex_m.ld)
target_link_options(spb_port_cortex_m INTERFACE -T${SPB_CORTEX_M_LINKER_SCRIPT}
  -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=free)

# The heap trap's _sbrk is linked into every image as a plain object, not from the archive:
# libc's malloc asks for _sbrk only after the spb archives have been scanned.
add_library(spb_heap_trap OBJECT ${CMAKE_CURRENT_SOURCE_DIR}/src/heap_trap.cpp)
target_link_libraries(spb_heap_trap PRIVATE spb_hal)
target_include_directories(spb_heap_trap PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
spb_shipping_flags(spb_heap_trap)

if(NOT SPB_MCU_SCALAR)
  set(SPB_MCU_SCALAR double)
endif()
find_program(SPB_SIZE NAMES ${CMAKE_SIZE} arm-none-eabi-size REQUIRED)

set(SPB_FIRMWARE_IMAGES "" CACHE INTERNAL "")

# spb_add_firmware(name source...): one bootable image <name>.elf linked against the core, the
# HAL and this port, with the image's scalar type as SPB_SCALAR; prints its size when built.
function(spb_add_firmware name)
  add_executable(${name} ${ARGN} $<TARGET_OBJECTS:spb_heap_trap>)
  target_link_libraries(${name} PRIVATE spb_port_cortex_m spb_hal spb_core)
  target_compile_definitions(${name} PRIVATE SPB_SCALAR=${SPB_MCU_SCALAR} EIGEN_NO_MALLOC)
  spb_warnings(${name})
  set_target_properties(${name} PROPERTIES SUFFIX .elf LINK_DEPENDS ${SPB_CORTEX_M_LINKER_SCRIPT})
  target_link_options(${name} PRIVATE -Wl,-Map=$<TARGET_FILE_DIR:${name}>/${name}.map)
  add_custom_command(TARGET ${name} POST_BUILD COMMAND ${SPB_SIZE} $<TARGET_FILE:${name}> VERBATIM)
  set(SPB_FIRMWARE_IMAGES ${SPB_FIRMWARE_IMAGES} ${name} CACHE INTERNAL "")
endfunction()

file(GLOB SPB_FIRMWARE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/firmware/*.cpp)
foreach(source ${SPB_FIRMWARE_SOURCES})
  get_filename_component(stem ${source} NAME_WE)
  spb_add_firmware(spb_${stem} ${source})
endforeach()

if(SPB_BUILD_TESTS AND EXISTS ${PROJECT_SOURCE_DIR}/tests/cross/target/CMakeLists.txt)
  add_subdirectory(${PROJECT_SOURCE_DIR}/tests/cross/target ${PROJECT_BINARY_DIR}/tests/cross/target)
endif()

# size_report: text/data/bss of each library (per object file, totals) and of each image.
set(size_libs $<TARGET_FILE:spb_core> $<TARGET_FILE:spb_hal> $<TARGET_FILE:spb_port_cortex_m>)
set(size_images)
foreach(image ${SPB_FIRMWARE_IMAGES})
  list(APPEND size_images $<TARGET_FILE:${image}>)
endforeach()
add_custom_target(size_report
  COMMAND ${SPB_SIZE} --totals ${size_libs}
  COMMAND ${SPB_SIZE} ${size_images}
  DEPENDS ${SPB_FIRMWARE_IMAGES} spb_core spb_hal spb_port_cortex_m VERBATIM)

# Probes that allocate on purpose, never built by default: tests/cross expects the link of
# spb_heap_trap_probe to fail and the symbol check of spb_operator_new_probe to fail.
foreach(probe heap_trap_probe operator_new_probe)
  add_executable(spb_${probe} EXCLUDE_FROM_ALL ${CMAKE_CURRENT_SOURCE_DIR}/probe/${probe}.cpp
    $<TARGET_OBJECTS:spb_heap_trap>)
  target_link_libraries(spb_${probe} PRIVATE spb_port_cortex_m)
  set_target_properties(spb_${probe} PROPERTIES SUFFIX .elf)
endforeach()
