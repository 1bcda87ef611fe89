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

# A compiler cache shared by every clone on the machine: paths are rewritten relative to the
# source tree and the build directory is not hashed, so a fresh clone of an unchanged tree
# (what CI builds) compiles from the cache. Off with -DCDLI_CCACHE=OFF.
option(CDLI_CCACHE "Compile through ccache when it is installed" ON)
find_program(CDLI_CCACHE_PROGRAM ccache)
if(CDLI_CCACHE AND CDLI_CCACHE_PROGRAM)
  set(cdli_launcher ${CMAKE_COMMAND} -E env CCACHE_BASEDIR=${CMAKE_SOURCE_DIR} CCACHE_NOHASHDIR=1
                    CCACHE_SLOPPINESS=include_file_mtime,include_file_ctime ${CDLI_CCACHE_PROGRAM})
  set(CMAKE_C_COMPILER_LAUNCHER ${cdli_launcher})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${cdli_launcher})
endif()

enable_testing()
find_package(GTest REQUIRED)

add_subdirectory(common)
add_subdirectory(firmware)
add_subdirectory(boards/linux)
add_subdirectory(host)
add_subdirectory(tests)
