# SPDX-License-Identifier: Apache-2.0
# CanPort backends for Linux, shared by the host and the firmware's Linux board.
add_library(cdli_canport STATIC
  can/factory.cpp
  can/mem_bus.cpp
  can/udp_bus.cpp
  can/socketcan.cpp
)
target_include_directories(cdli_canport PUBLIC .)
target_link_libraries(cdli_canport PUBLIC cdli_common)
target_compile_features(cdli_canport PUBLIC cxx_std_17)
