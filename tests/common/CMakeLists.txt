# SPDX-License-Identifier: Apache-2.0
foreach(t test_crc test_codec test_e2e test_receive)
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE cdli_common GTest::gtest_main)
  target_include_directories(${t} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  gtest_discover_tests(${t} DISCOVERY_TIMEOUT 30)
endforeach()
