# arm-none-eabi-gcc.cmake: an example CMake toolchain file for bare-metal Cortex-M (written by `fjr`).
#     cmake -S DIR -B build-m4 -DCMAKE_TOOLCHAIN_FILE=path/to/arm-none-eabi-gcc.cmake
# Cortex-M4F by default; another core, e.g. a Cortex-M3 or M0+ without FPU:
#     -DFJR_ARM_FLAGS="-mthumb -mcpu=cortex-m3 -mfloat-abi=soft"
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)

set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_CXX_COMPILER arm-none-eabi-g++)
set(CMAKE_ASM_COMPILER arm-none-eabi-gcc)
set(CMAKE_AR arm-none-eabi-ar)
set(CMAKE_RANLIB arm-none-eabi-ranlib)
# no operating system to link a test program against: try-compile static libraries only
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

set(FJR_ARM_FLAGS "-mthumb -mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard"
    CACHE STRING "core and floating-point flags of arm-none-eabi-gcc")
set(CMAKE_C_FLAGS_INIT "${FJR_ARM_FLAGS} -ffunction-sections -fdata-sections")
set(CMAKE_CXX_FLAGS_INIT "${FJR_ARM_FLAGS} -ffunction-sections -fdata-sections")
set(CMAKE_EXE_LINKER_FLAGS_INIT "--specs=nano.specs --specs=nosys.specs -Wl,--gc-sections")

set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
