# Cortex-M7 (double-precision FPU, hard-float ABI): the double build, emulated as QEMU's
# mps2-an500. Scalar type of the firmware: double.
set(SPB_CPU_FLAGS "-mcpu=cortex-m7 -mthumb -mfpu=fpv5-d16 -mfloat-abi=hard")
set(SPB_MCU_SCALAR double CACHE STRING "Scalar type of the firmware images")
set(SPB_MCU_BOARD mps2-an500 CACHE STRING "QEMU machine that runs the images")
include(${CMAKE_CURRENT_LIST_DIR}/arm-none-eabi.cmake)
