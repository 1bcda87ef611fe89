# SPDX-License-Identifier: Apache-2.0
cmake_minimum_required(VERSION 3.25)
# C is enabled because Cyclone DDS's idlc emits .c files that would otherwise be skipped.
project(cdli VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(CDLI_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(CDLI_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(CDLI_BENCH "Build Google Benchmark programs" ON)

include(cmake/flags.cmake)

enable_testing()
find_package(GTest REQUIRED)

add_subdirectory(common)
add_subdirectory(firmware)
add_subdirectory(boards/linux)
add_subdirectory(host)
add_subdirectory(tests)
