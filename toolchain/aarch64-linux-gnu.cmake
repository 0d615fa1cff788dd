# Cross toolchain for 64-bit ARM Linux (Debian g++-aarch64-linux-gnu). Executables run on the
# build machine through qemu-user (Debian qemu-user-static), so ctest works unchanged.
# Header-only host packages (Eigen's CMake config) are found from the host as well as the
# target root; libraries and programs come from the target root only. GoogleTest is built
# from /usr/src/googletest by tests/CMakeLists.txt because Debian's libgtest is x86 only.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)

set(SPB_CROSS_TRIPLE aarch64-linux-gnu)
set(CMAKE_C_COMPILER ${SPB_CROSS_TRIPLE}-gcc)
set(CMAKE_CXX_COMPILER ${SPB_CROSS_TRIPLE}-g++)
set(CMAKE_FIND_ROOT_PATH /usr/${SPB_CROSS_TRIPLE})

find_program(SPB_QEMU_AARCH64 NAMES qemu-aarch64-static qemu-aarch64)
if(SPB_QEMU_AARCH64)
  set(CMAKE_CROSSCOMPILING_EMULATOR ${SPB_QEMU_AARCH64} -L /usr/${SPB_CROSS_TRIPLE})
endif()

set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)
