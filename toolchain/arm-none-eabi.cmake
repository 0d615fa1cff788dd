# Common bare-metal toolchain for Arm Cortex-M (Debian gcc-arm-none-eabi with
# libstdc++-arm-none-eabi-newlib). Do not use directly: cortex-m4f.cmake or cortex-m7.cmake
# set SPB_CPU_FLAGS and include this file. Selects the firmware build (SPB_FIRMWARE=ON):
# core and hal as static libraries plus the images of port/cortex_m.
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)

set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_CXX_COMPILER arm-none-eabi-g++)
set(CMAKE_ASM_COMPILER arm-none-eabi-gcc)
set(CMAKE_AR arm-none-eabi-ar)
set(CMAKE_RANLIB arm-none-eabi-ranlib)
set(CMAKE_OBJCOPY arm-none-eabi-objcopy CACHE FILEPATH "objcopy for the target")
set(CMAKE_SIZE arm-none-eabi-size CACHE FILEPATH "size for the target")
set(CMAKE_NM arm-none-eabi-nm CACHE FILEPATH "nm for the target")
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

set(SPB_FIRMWARE ON CACHE BOOL "Bare-metal build" FORCE)
set(SPB_BUILD_APPS OFF CACHE BOOL "" FORCE)
set(SPB_BUILD_BENCH OFF CACHE BOOL "" FORCE)

# Embedded C++: no exceptions, RTTI or thread-safe static guards; one section per function and
# object so the linker drops what is unused; math without errno so sqrt is one instruction.
set(SPB_MCU_FLAGS "${SPB_CPU_FLAGS} -fno-exceptions -fno-rtti -fno-threadsafe-statics -ffunction-sections -fdata-sections -fno-math-errno")
set(CMAKE_C_FLAGS_INIT "${SPB_CPU_FLAGS} -ffunction-sections -fdata-sections -fno-math-errno")
set(CMAKE_CXX_FLAGS_INIT "${SPB_MCU_FLAGS}")
set(CMAKE_ASM_FLAGS_INIT "${SPB_CPU_FLAGS}")
# newlib-nano without libnosys: no _sbrk exists, so anything that reaches malloc fails to link.
set(CMAKE_EXE_LINKER_FLAGS_INIT "${SPB_CPU_FLAGS} --specs=nano.specs -nostartfiles -Wl,--gc-sections")

# Eigen is header-only: its CMake config and headers come from the host.
set(CMAKE_FIND_ROOT_PATH /usr/lib/arm-none-eabi)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)
