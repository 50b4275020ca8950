# CMake toolchain: Zynq-7000 PS (dual Cortex-A9, NEON, hard float) with Debian's
# gcc-arm-linux-gnueabihf and the :armhf multiarch libraries (cmocka, lapacke; yyjson is built from source).
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR arm)
set(CMAKE_C_COMPILER arm-linux-gnueabihf-gcc)
set(CMAKE_LIBRARY_ARCHITECTURE arm-linux-gnueabihf)
set(CMAKE_C_FLAGS_INIT "-mcpu=cortex-a9 -mfpu=neon -mfloat-abi=hard")
# find only armhf libraries and headers from the multiarch tree
set(CMAKE_FIND_ROOT_PATH /usr/lib/arm-linux-gnueabihf /usr/arm-linux-gnueabihf)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE BOTH)
# tests run under user-mode QEMU emulating the board's CPU. No -L: the dynamic tests use the
# multiarch armhf loader and libraries (libc6:armhf); -L /usr/arm-linux-gnueabihf would mix in
# the cross toolchain's libc and crash in pthread_create.
set(CMAKE_CROSSCOMPILING_EMULATOR qemu-arm;-cpu;cortex-a9)
