# SPDX-License-Identifier: Apache-2.0
# The live system's tests (issue 8 sections 4 and 7): 19 real-time processes per scenario on 2
# cores cannot keep their periods under the sanitizers, so, as tests/bridge, release builds only.
# cdli-sim's real-time core without processes: fast, and under the sanitizers too.
if(TARGET cdli_live)
  add_executable(test_live_sim test_live_sim.cpp)
  target_link_libraries(test_live_sim PRIVATE cdli_live cdli_test_alloc GTest::gtest_main)
  target_include_directories(test_live_sim PRIVATE ${CMAKE_SOURCE_DIR}/boards/linux)
  cdli_host(test_live_sim)
  gtest_discover_tests(test_live_sim TEST_PREFIX "live." PROPERTIES TIMEOUT 60)
endif()

if(CDLI_SANITIZE OR NOT TARGET cdli-launch)
  return()
endif()
add_executable(test_live test_live.cpp)
target_link_libraries(test_live PRIVATE cdli_dds cdli_rt cdli_canport cdli_control GTest::gtest_main)
target_compile_definitions(test_live PRIVATE CDLI_LAUNCH_BIN="$<TARGET_FILE:cdli-launch>")
add_dependencies(test_live cdli-launch)
cdli_host(test_live)
gtest_discover_tests(test_live TEST_PREFIX "live." PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE
  ENVIRONMENT "CYCLONEDDS_URI=file://${CMAKE_SOURCE_DIR}/scripts/cyclonedds-loopback.xml")

add_executable(cdli-live-dds-peer dds_peer.cpp)
target_link_libraries(cdli-live-dds-peer PRIVATE cdli_dds cdli_rt)
cdli_host(cdli-live-dds-peer)
add_executable(test_live_partition test_partition.cpp)
target_link_libraries(test_live_partition PRIVATE cdli_rt GTest::gtest_main)
target_compile_definitions(test_live_partition PRIVATE CDLI_DDS_PEER_BIN="$<TARGET_FILE:cdli-live-dds-peer>")
add_dependencies(test_live_partition cdli-live-dds-peer)
cdli_host(test_live_partition)
# Its own DDS configuration per namespace (the veth pair), not the loopback one.
gtest_discover_tests(test_live_partition TEST_PREFIX "live." PROPERTIES TIMEOUT 60 RUN_SERIAL TRUE)

# Issue 8 section 6: the live processes on SocketCAN (vcan). Skipped on a kernel without AF_CAN;
# scripts/vm/socketcan-vm.sh runs it in its VM (it copies the three executables at these paths).
add_executable(test_live_vcan test_live_vcan.cpp)
target_link_libraries(test_live_vcan PRIVATE cdli_live cdli_dds cdli_rt GTest::gtest_main)
target_compile_definitions(test_live_vcan PRIVATE CDLI_SIM_BIN="$<TARGET_FILE:cdli-sim>"
  CDLI_REEL_BIN="$<TARGET_FILE:cdli-reel>" CDLI_BRIDGE_BIN="$<TARGET_FILE:cdli-bridge>"
  CDLI_DDS_CONFIG="file://${CMAKE_SOURCE_DIR}/scripts/cyclonedds-loopback.xml")
add_dependencies(test_live_vcan cdli-sim cdli-reel cdli-bridge)
cdli_host(test_live_vcan)
gtest_discover_tests(test_live_vcan TEST_PREFIX "live." PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE
  ENVIRONMENT "CYCLONEDDS_URI=file://${CMAKE_SOURCE_DIR}/scripts/cyclonedds-loopback.xml")
