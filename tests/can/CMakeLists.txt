# SPDX-License-Identifier: Apache-2.0
add_executable(test_mem_bus test_mem_bus.cpp)
target_link_libraries(test_mem_bus PRIVATE cdli_canport GTest::gtest_main)
gtest_discover_tests(test_mem_bus)

add_executable(test_udp_bus test_udp_bus.cpp)
target_link_libraries(test_udp_bus PRIVATE cdli_canport GTest::gtest_main)
# The load test paces 10000 cycles of 1 ms in real time; 120 s leaves room for a loaded
# machine and for ASan+UBSan.
gtest_discover_tests(test_udp_bus PROPERTIES TIMEOUT 120)
include(socketcan.cmake)

add_executable(test_port_errors test_port_errors.cpp)
target_link_libraries(test_port_errors PRIVATE cdli_canport GTest::gtest_main)
gtest_discover_tests(test_port_errors)
