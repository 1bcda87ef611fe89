# SPDX-License-Identifier: Apache-2.0
# The lockstep SIL of the whole machine (issue 7 section 4): plant, 16 firmware cores, host, faults.
add_library(cdli_sil STATIC
  src/bus_host.cpp
  src/fault_port.cpp
  src/faults.cpp
  src/sil.cpp
)
target_include_directories(cdli_sil PUBLIC include)
target_link_libraries(cdli_sil PUBLIC cdli_sim cdli_control cdli_vem cdli_fw_core cdli_canport cdli_mechanics)
cdli_host(cdli_sil)

find_package(nlohmann_json REQUIRED)
add_executable(cdli-sil tools/cdli_sil.cpp)
target_link_libraries(cdli-sil PRIVATE cdli_sil cdli_plot nlohmann_json::nlohmann_json)
cdli_host(cdli-sil)
