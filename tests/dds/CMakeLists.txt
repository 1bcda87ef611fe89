# SPDX-License-Identifier: Apache-2.0
add_executable(test_dds test_dds.cpp)
target_link_libraries(test_dds PRIVATE cdli_dds GTest::gtest)
cdli_host(test_dds)
gtest_discover_tests(test_dds TEST_PREFIX "dds." PROPERTIES TIMEOUT 60
  ENVIRONMENT "CYCLONEDDS_URI=file://${CMAKE_SOURCE_DIR}/scripts/cyclonedds-loopback.xml")
add_executable(test_authority test_authority.cpp)
target_link_libraries(test_authority PRIVATE cdli_dds GTest::gtest_main)
cdli_host(test_authority)
gtest_discover_tests(test_authority TEST_PREFIX "dds." PROPERTIES TIMEOUT 60)
