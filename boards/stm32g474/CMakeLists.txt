# SPDX-License-Identifier: Apache-2.0
# The reel firmware for the STM32G474: its own CMake tree, configured with the ARM toolchain file
#   cmake -S boards/stm32g474 -B build/arm-stm32g474 -DCMAKE_TOOLCHAIN_FILE=cmake/arm-none-eabi.cmake
# (scripts/firmware/build.sh does exactly this).
cmake_minimum_required(VERSION 3.25)
project(cdli_stm32g474 LANGUAGES CXX)
if(NOT CMAKE_CROSSCOMPILING)
  message(FATAL_ERROR "boards/stm32g474 is an ARM tree: configure it with -DCMAKE_TOOLCHAIN_FILE=cmake/arm-none-eabi.cmake")
endif()
include(${CMAKE_CURRENT_SOURCE_DIR}/../../cmake/arm-firmware.cmake)

set(CDLI_NODE 0 CACHE STRING "the reel's node index 0..7 (until the strap pins are read)")
set(CDLI_PLATFORM 0 CACHE STRING "0 left, 1 right")

add_executable(cdli-reel-stm32g474
  startup.cpp
  runtime.cpp
  clock_tree.cpp
  drivers.cpp
  fdcan.cpp
  main.cpp
)
target_include_directories(cdli-reel-stm32g474 PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(cdli-reel-stm32g474 PRIVATE CDLI_NODE=${CDLI_NODE} CDLI_PLATFORM=${CDLI_PLATFORM})
target_link_libraries(cdli-reel-stm32g474 PRIVATE cdli_fw_core_arm)
cdli_arm_image(cdli-reel-stm32g474 ${CMAKE_CURRENT_SOURCE_DIR}/stm32g474.ld)
