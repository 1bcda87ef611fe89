# SPDX-License-Identifier: Apache-2.0
# Every firmware-core case (FWTEST) in one GoogleTest program; the same sources run on
# Cortex-M4 under the freestanding runner of the firmware-target issue.
file(GLOB CDLI_FW_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(CDLI_FW_TEST_SOURCES)
  add_executable(test_fw_core ${CDLI_FW_TEST_SOURCES})
  target_link_libraries(test_fw_core PRIVATE cdli_fw_core cdli_fwtest_gtest)
  if(TARGET cdli_plant)
    target_link_libraries(test_fw_core PRIVATE cdli_plant)
  endif()
  target_include_directories(test_fw_core PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  gtest_discover_tests(test_fw_core DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120)
endif()
