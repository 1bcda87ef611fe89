# SPDX-License-Identifier: Apache-2.0
# cdli-bridge: the live system's host (docs/bridge.md).
add_library(cdli_bridge STATIC src/bridge.cpp src/dds_waiter.cpp src/recorder.cpp)
target_include_directories(cdli_bridge PUBLIC include)
target_link_libraries(cdli_bridge PUBLIC cdli_control cdli_dds cdli_rt cdli_haptics cdli_canport PRIVATE cdli_fw_core)
cdli_host(cdli_bridge)

add_executable(cdli-bridge src/bridge_main.cpp)
target_link_libraries(cdli-bridge PRIVATE cdli_bridge)
target_compile_definitions(cdli-bridge PRIVATE CDLI_DEFAULT_CONFIG="${CMAKE_SOURCE_DIR}/host/config/cdli.yaml")
cdli_host(cdli-bridge)
