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
# The contact-set latency tool (scripts/bench.sh runs it beside ddsperf): >= 90 % of the samples of a 1 s
# run at 200 Hz arrives through the real publisher and the contact topic's QoS (no timing
# asserted here: the figures are the benchmark's), and a bad argument is refused by name.
if(TARGET cdli-dds-latency)
  add_test(NAME dds.ContactLatencyToolReceivesNineTenthsOfTheSamples
           COMMAND cdli-dds-latency --seconds 1 --rate-hz 200 --domain 201)
  set_tests_properties(dds.ContactLatencyToolReceivesNineTenthsOfTheSamples PROPERTIES TIMEOUT 60
    ENVIRONMENT "CYCLONEDDS_URI=file://${CMAKE_SOURCE_DIR}/scripts/cyclonedds-loopback.xml")
  add_test(NAME dds.ContactLatencyToolRefusesABadRateByName COMMAND cdli-dds-latency --rate-hz fast)
  set_tests_properties(dds.ContactLatencyToolRefusesABadRateByName PROPERTIES
    PASS_REGULAR_EXPRESSION "--rate-hz: 'fast' is not a number")
endif()
