# Cortex-M4F (single-precision FPU, hard-float ABI): the float build, emulated as QEMU's
# mps2-an386. Scalar type of the firmware: float.
set(SPB_CPU_FLAGS "-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard")
set(SPB_MCU_SCALAR float CACHE STRING "Scalar type of the firmware images")
set(SPB_MCU_BOARD mps2-an386 CACHE STRING "QEMU machine that runs the images")
include(${CMAKE_CURRENT_LIST_DIR}/arm-none-eabi.cmake)
