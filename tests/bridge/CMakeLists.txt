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

# The flight recorder: its ring, its file and its cycle's allocations (none), also under the sanitizers.
add_executable(test_bridge_recorder test_recorder.cpp)
target_link_libraries(test_bridge_recorder PRIVATE cdli_bridge cdli_test_alloc GTest::gtest_main)
cdli_host(test_bridge_recorder)
gtest_discover_tests(test_bridge_recorder TEST_PREFIX "bridge." PROPERTIES TIMEOUT 60)

# The DDS thread's waitset and the contact path through the bridge (in-memory buses, DDS on the
# loopback config), also under the sanitizers.
add_executable(test_bridge_dds test_bridge_dds.cpp)
target_link_libraries(test_bridge_dds PRIVATE cdli_bridge cdli_vem GTest::gtest_main)
cdli_host(test_bridge_dds)
gtest_discover_tests(test_bridge_dds TEST_PREFIX "bridge." PROPERTIES TIMEOUT 90
  ENVIRONMENT "CYCLONEDDS_URI=file://${CMAKE_SOURCE_DIR}/scripts/cyclonedds-loopback.xml")

# The start-up self-test's latched-reel check: a ReelLink on an in-memory bus, and the whole
# bridge against 16 firmware cores on UDP buses in one process (also under the sanitizers).
if(TARGET cdli_plant)
  add_executable(test_bridge_selftest test_bridge_selftest.cpp)
  target_link_libraries(test_bridge_selftest PRIVATE cdli_bridge cdli_fw_core cdli_plant GTest::gtest_main)
  target_include_directories(test_bridge_selftest PRIVATE ${CMAKE_SOURCE_DIR}/tests/control
    ${CMAKE_SOURCE_DIR}/tests/firmware ${CMAKE_SOURCE_DIR}/boards/linux)
  cdli_host(test_bridge_selftest)
  gtest_discover_tests(test_bridge_selftest TEST_PREFIX "bridge." PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE
    ENVIRONMENT "CYCLONEDDS_URI=file://${CMAKE_SOURCE_DIR}/scripts/cyclonedds-loopback.xml")
endif()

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
