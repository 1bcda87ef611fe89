# SPDX-License-Identifier: Apache-2.0
add_library(cdli_plot STATIC util/plot.cpp)
target_include_directories(cdli_plot PUBLIC util)
cdli_host(cdli_plot)

add_library(cdli_cantool STATIC
  tools/busload.cpp
  tools/candump.cpp
  tools/protocol_doc.cpp
)
target_include_directories(cdli_cantool PUBLIC tools)
target_link_libraries(cdli_cantool PUBLIC cdli_common)
cdli_host(cdli_cantool)

add_executable(cdli-can tools/cdli_can.cpp)
target_link_libraries(cdli-can PRIVATE cdli_cantool cdli_canport cdli_plot)
cdli_host(cdli-can)

add_executable(cdli-reel-demo tools/reel_demo.cpp)
target_link_libraries(cdli-reel-demo PRIVATE cdli_common cdli_canport cdli_plot)
cdli_host(cdli-reel-demo)
add_subdirectory(rt)
add_subdirectory(dds)
add_subdirectory(haptics)
add_executable(cdli-gait-replay tools/cdli_gait_replay.cpp)
target_link_libraries(cdli-gait-replay PRIVATE cdli_haptics cdli_plot)
target_compile_definitions(cdli-gait-replay PRIVATE
  CDLI_GAIT_FILE="${CMAKE_SOURCE_DIR}/../shared/data/gait/opensim_subject01_walk_grf.mot")
cdli_host(cdli-gait-replay)
# The contact-set latency over DDS (run beside ddsperf by scripts/bench.sh).
add_executable(cdli-dds-latency tools/cdli_dds_latency.cpp)
target_link_libraries(cdli-dds-latency PRIVATE cdli_haptics)
cdli_host(cdli-dds-latency)

add_subdirectory(mechanics)

# The VEM stand-in (the simulator issue).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/vem/CMakeLists.txt AND TARGET cdli_haptics)
  add_subdirectory(vem)
endif()

# The host controller: the 1 kHz cycle of both platforms and the reel links (before sim and sil).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/control/CMakeLists.txt AND TARGET cdli_haptics AND TARGET cdli_mechanics)
  add_subdirectory(control)
endif()
# The live system's host (issue 8), on the controller, DDS and the real-time support.
if(TARGET cdli_control AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bridge/CMakeLists.txt)
  add_subdirectory(bridge)
endif()
# The operator's dashboard and CLI (issue 9), on the live system's DDS topics.
if(TARGET cdli_dds AND TARGET cdli_haptics AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/CMakeLists.txt)
  add_subdirectory(dashboard)
endif()
if(TARGET cdli_dashboard_api AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/ctl/CMakeLists.txt)
  add_subdirectory(ctl)
endif()
find_package(Threads REQUIRED)
add_executable(cdli-workspace tools/cdli_workspace.cpp)
target_link_libraries(cdli-workspace PRIVATE cdli_mechanics cdli_plot Threads::Threads)
cdli_host(cdli-workspace)
add_executable(cdli-design tools/cdli_design.cpp)
target_link_libraries(cdli-design PRIVATE cdli_mechanics Threads::Threads)
cdli_host(cdli-design)

# The mechanism in software (the simulator issue); last, so that it sees every host library.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/sim/CMakeLists.txt AND TARGET cdli_mechanics)
  add_subdirectory(sim)
endif()
find_package(nlohmann_json REQUIRED)
add_executable(cdli-otd tools/cdli_otd.cpp)
target_link_libraries(cdli-otd PRIVATE cdli_mechanics nlohmann_json::nlohmann_json)
cdli_host(cdli-otd)

# The lockstep SIL (issue 7 section 4); after sim, on top of every host library.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/sil/CMakeLists.txt AND TARGET cdli_sim AND TARGET cdli_control AND TARGET cdli_vem)
  add_subdirectory(sil)
endif()

# The live system's processes (issue 8 section 4); after the SIL, whose pieces they reuse.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/live/CMakeLists.txt AND TARGET cdli_sil AND TARGET cdli_dds)
  add_subdirectory(live)
endif()
