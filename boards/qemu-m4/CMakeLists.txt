# SPDX-License-Identifier: Apache-2.0
# The Cortex-M4F emulation target (QEMU mps2-an386): the firmware core's FWTEST cases under a
# freestanding runner, and the reel benchmark (instruction counts, painted stack). Its own CMake
# tree, configured with the ARM toolchain file (scripts/firmware/build.sh).
cmake_minimum_required(VERSION 3.25)
project(cdli_qemu_m4 LANGUAGES CXX)
if(NOT CMAKE_CROSSCOMPILING)
  message(FATAL_ERROR "boards/qemu-m4 is an ARM tree: configure it with -DCMAKE_TOOLCHAIN_FILE=cmake/arm-none-eabi.cmake")
endif()
include(${CMAKE_CURRENT_SOURCE_DIR}/../../cmake/arm-firmware.cmake)

set(CDLI_STM32_DIR ${CDLI_ROOT}/boards/stm32g474)
set(CDLI_QEMU_LD ${CMAKE_CURRENT_SOURCE_DIR}/qemu-m4.ld)

add_library(cdli_qemu_board STATIC
  startup.cpp
  semihosting.cpp
  ${CDLI_STM32_DIR}/runtime.cpp
)
target_include_directories(cdli_qemu_board PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CDLI_STM32_DIR})
target_link_libraries(cdli_qemu_board PUBLIC cdli_fw_core_arm)

# The reel plant model: freestanding, used by the plant and tracking cases.
file(GLOB CDLI_PLANT_SOURCES CONFIGURE_DEPENDS ${CDLI_ROOT}/common/src/plant/*.cpp)
add_library(cdli_plant_arm STATIC ${CDLI_PLANT_SOURCES})
target_include_directories(cdli_plant_arm PUBLIC ${CDLI_ROOT}/common/include)
target_compile_features(cdli_plant_arm PUBLIC cxx_std_17)

# Every hardware-independent FWTEST case: the same glob as tests/firmware/CMakeLists.txt.
file(GLOB CDLI_FW_TEST_SOURCES CONFIGURE_DEPENDS ${CDLI_ROOT}/tests/firmware/*.cpp)
add_executable(fwtest-m4 fwtest_main.cpp ${CDLI_FW_TEST_SOURCES})
target_include_directories(fwtest-m4 PRIVATE ${CDLI_ROOT}/firmware/testing ${CDLI_ROOT}/tests/firmware)
# The startup objects come from a library: keep the vector table and the handlers.
target_link_libraries(fwtest-m4 PRIVATE -Wl,--whole-archive cdli_qemu_board -Wl,--no-whole-archive cdli_plant_arm)
cdli_arm_image(fwtest-m4 ${CDLI_QEMU_LD})

# The reel benchmark: one ReelController on the fake HAL, ticked through its states; counts
# instructions with the SysTick under -icount and reads the painted stack.
add_executable(reel-bench-m4 bench_main.cpp)
target_include_directories(reel-bench-m4 PRIVATE ${CDLI_ROOT}/tests/firmware)
target_link_libraries(reel-bench-m4 PRIVATE -Wl,--whole-archive cdli_qemu_board -Wl,--no-whole-archive)
target_link_options(reel-bench-m4 PRIVATE -Wl,--defsym=_stack_size=8192)
cdli_arm_image(reel-bench-m4 ${CDLI_QEMU_LD})
