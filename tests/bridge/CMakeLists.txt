# SPDX-License-Identifier: Apache-2.0
# 17 real-time processes on 2 cores: under ASan the reels' 1 kHz loops cannot keep time (their
# emulated IWDG resets them), so the live test is a release-build test; the bridge's code under
# the sanitizers is left to the lockstep SIL (which runs the same controller in one process).
# What the bridge publishes per reel and per bus: a unit test on the in-memory bus, also under
# the sanitizers.
add_executable(test_bridge_reel_entry test_reel_entry.cpp)
target_link_libraries(test_bridge_reel_entry PRIVATE cdli_bridge GTest::gtest_main)
cdli_host(test_bridge_reel_entry)
gtest_discover_tests(test_bridge_reel_entry TEST_PREFIX "bridge." PROPERTIES TIMEOUT 60)

if(CDLI_SANITIZE)
  return()
endif()
add_executable(test_bridge_live test_bridge_live.cpp)
target_link_libraries(test_bridge_live PRIVATE cdli_bridge GTest::gtest_main)
target_compile_definitions(test_bridge_live PRIVATE CDLI_REEL_BIN="$<TARGET_FILE:cdli-reel>"
  CDLI_CONFIG="${CMAKE_SOURCE_DIR}/host/config/cdli.yaml")
add_dependencies(test_bridge_live cdli-reel)
cdli_host(test_bridge_live)
# 17 real-time processes: run alone, so that no other test's load makes a false alarm.
gtest_discover_tests(test_bridge_live TEST_PREFIX "bridge." PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE)
