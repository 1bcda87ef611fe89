# SPDX-License-Identifier: Apache-2.0
# The reel controller core: freestanding C++17, no heap, no exceptions, no RTTI.
file(GLOB CDLI_FW_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/core/*.cpp)
add_library(cdli_fw_core STATIC ${CDLI_FW_CORE_SOURCES})
target_include_directories(cdli_fw_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cdli_fw_core PUBLIC cdli_common)
cdli_freestanding(cdli_fw_core)

# The freestanding test layer, and its GoogleTest runner for x86.
add_library(cdli_fwtest_gtest STATIC testing/fwtest_gtest.cpp)
target_include_directories(cdli_fwtest_gtest PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/testing)
target_link_libraries(cdli_fwtest_gtest PUBLIC GTest::gtest)
