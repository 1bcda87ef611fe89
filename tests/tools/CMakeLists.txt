# SPDX-License-Identifier: Apache-2.0
foreach(t test_busload test_candump test_docs)
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE cdli_cantool GTest::gtest_main)
  target_include_directories(${t} PRIVATE ${CMAKE_SOURCE_DIR}/tests/common)
  target_compile_definitions(${t} PRIVATE CDLI_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  cdli_host(${t})
  gtest_discover_tests(${t} DISCOVERY_TIMEOUT 30)
endforeach()
