# SPDX-License-Identifier: Apache-2.0
# The live system's processes (issue 8 section 4): cdli-sim (the plant and walker behind the
# reels' HIL slots) and cdli-launch (docs/live.md).
add_library(cdli_live STATIC src/live_sim.cpp src/provision.cpp)
target_include_directories(cdli_live PUBLIC include)
target_include_directories(cdli_live PRIVATE ${CMAKE_SOURCE_DIR}/boards/linux)
target_link_libraries(cdli_live PUBLIC cdli_sil cdli_rt cdli_fw_core cdli_mechanics)
cdli_host(cdli_live)

add_executable(cdli-sim tools/cdli_sim.cpp)
target_link_libraries(cdli-sim PRIVATE cdli_live cdli_dds)
cdli_host(cdli-sim)

if(TARGET cdli-reel AND TARGET cdli-bridge AND TARGET cdli-vem)
  add_executable(cdli-launch tools/cdli_launch.cpp)
  target_link_libraries(cdli-launch PRIVATE cdli_live cdli_dds)
  target_link_libraries(cdli-launch PRIVATE rt)
  # The dashboard is another helper's: used when its executable exists at run time.
  target_compile_definitions(cdli-launch PRIVATE
    CDLI_SIM_BIN="$<TARGET_FILE:cdli-sim>"
    CDLI_REEL_BIN="$<TARGET_FILE:cdli-reel>"
    CDLI_VEM_BIN="$<TARGET_FILE:cdli-vem>"
    CDLI_BRIDGE_BIN="$<TARGET_FILE:cdli-bridge>"
    CDLI_DASHBOARD_BIN="${CMAKE_BINARY_DIR}/host/dashboard/cdli-dashboard"
    CDLI_DDS_CONFIG="file://${CMAKE_SOURCE_DIR}/scripts/cyclonedds-loopback.xml")
  add_dependencies(cdli-launch cdli-sim cdli-reel cdli-vem cdli-bridge)
  cdli_host(cdli-launch)
endif()

# The live timing figures of issue 8 section 8 (make bench): the bridge with 16 cdli-reel.
if(TARGET cdli-reel AND TARGET cdli_bridge)
  add_executable(cdli-live-bench tools/cdli_live_bench.cpp)
  target_link_libraries(cdli-live-bench PRIVATE cdli_live cdli_bridge cdli_canport)
  target_compile_definitions(cdli-live-bench PRIVATE
    CDLI_REEL_BIN="$<TARGET_FILE:cdli-reel>"
    CDLI_DEFAULT_CONFIG="${CMAKE_SOURCE_DIR}/host/config/cdli.yaml"
    CDLI_DDS_CONFIG="file://${CMAKE_SOURCE_DIR}/scripts/cyclonedds-loopback.xml")
  add_dependencies(cdli-live-bench cdli-reel)
  cdli_host(cdli-live-bench)
endif()
