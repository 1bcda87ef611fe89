# SPDX-License-Identifier: Apache-2.0
# Toolchain file for the Cortex-M4F firmware trees (Debian's gcc-arm-none-eabi 12 + newlib).
# Used only by the separate ARM build trees (build/arm-*); the host tree never sees it.
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)

set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_CXX_COMPILER arm-none-eabi-g++)
set(CMAKE_ASM_COMPILER arm-none-eabi-gcc)
set(CMAKE_OBJCOPY arm-none-eabi-objcopy CACHE FILEPATH "")
set(CMAKE_SIZE arm-none-eabi-size CACHE FILEPATH "")
set(CMAKE_NM arm-none-eabi-nm CACHE FILEPATH "")

# A try-compile cannot link without a linker script: check the compiler with a library.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

# The STM32G474 core (and QEMU's mps2-an386): Cortex-M4 with the single-precision FPU, hard-float
# ABI so float arguments travel in s-registers. Selects newlib's thumb/v7e-m+fp/hard multilib.
set(CDLI_ARM_CPU_FLAGS "-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard")
set(CMAKE_C_FLAGS_INIT "${CDLI_ARM_CPU_FLAGS}")
set(CMAKE_CXX_FLAGS_INIT "${CDLI_ARM_CPU_FLAGS}")
set(CMAKE_ASM_FLAGS_INIT "${CDLI_ARM_CPU_FLAGS}")
set(CMAKE_EXE_LINKER_FLAGS_INIT "${CDLI_ARM_CPU_FLAGS}")

set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
