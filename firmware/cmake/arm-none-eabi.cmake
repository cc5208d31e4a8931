# Toolchain file: the controller library for a Cortex-M board with arm-none-eabi-gcc, as a board project
# builds it.
#   cmake -S firmware -B build/cm4 -DCMAKE_TOOLCHAIN_FILE=firmware/cmake/arm-none-eabi.cmake -DVDC_CPU=cortex-m4
# VDC_CPU: cortex-m4 (FPv4-SP, hard float: the M4F) or cortex-m7 (FPv5-D16, hard float: the M7), with the CPU
# flags of the images (firmware/targets/cortex-m/Makefile). The optimisation is CMAKE_BUILD_TYPE's; the images'
# measured per-file choices (firmware/targets/common/opt.mk) are the Makefiles' only.
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)
set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_AR arm-none-eabi-ar)
set(CMAKE_RANLIB arm-none-eabi-ranlib)
# no startup code or linker script here: a board project brings its own, so try_compile builds a library
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

set(VDC_CPU "cortex-m4" CACHE STRING "cortex-m4 (M4F) or cortex-m7 (M7)")
set_property(CACHE VDC_CPU PROPERTY STRINGS cortex-m4 cortex-m7)
if(VDC_CPU STREQUAL "cortex-m4")
  set(_vdc_cpu_flags "-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard")
elseif(VDC_CPU STREQUAL "cortex-m7")
  set(_vdc_cpu_flags "-mcpu=cortex-m7 -mthumb -mfpu=fpv5-d16 -mfloat-abi=hard")
else()
  message(FATAL_ERROR "VDC_CPU is ${VDC_CPU}: cortex-m4 or cortex-m7")
endif()
set(CMAKE_C_FLAGS_INIT "${_vdc_cpu_flags} -fno-math-errno -ffunction-sections -fdata-sections")
set(CMAKE_EXE_LINKER_FLAGS_INIT "${_vdc_cpu_flags} -specs=nano.specs -specs=nosys.specs -Wl,--gc-sections")

set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
