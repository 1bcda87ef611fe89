# SPDX-License-Identifier: Apache-2.0
include(GoogleTest)
add_subdirectory(common)
add_subdirectory(tools)
add_subdirectory(can)
add_subdirectory(firmware)
add_subdirectory(reel)
add_subdirectory(fuzz)
add_subdirectory(bench)
