# SPDX-License-Identifier: Apache-2.0
add_executable(test_dds test_dds.cpp)
target_link_libraries(test_dds PRIVATE cdli_dds GTest::gtest)
cdli_host(test_dds)
gtest_discover_tests(test_dds TEST_PREFIX "dds." PROPERTIES TIMEOUT 60
  ENVIRONMENT "CYCLONEDDS_URI=file://${CMAKE_SOURCE_DIR}/scripts/cyclonedds-loopback.xml")
