# SPDX-License-Identifier: Apache-2.0
add_executable(test_rt test_rt.cpp)
target_link_libraries(test_rt PRIVATE cdli_rt GTest::gtest_main)
cdli_host(test_rt)
gtest_discover_tests(test_rt TEST_PREFIX "rt." PROPERTIES TIMEOUT 60)
# The probe runs and reports (no timing asserted: speed is for `make bench`).
add_test(NAME rt.probe_reports COMMAND cdli-rt-probe --seconds 0.2 --json)
set_tests_properties(rt.probe_reports PROPERTIES PASS_REGULAR_EXPRESSION "\"cycles\":200,")
