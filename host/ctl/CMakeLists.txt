# SPDX-License-Identifier: Apache-2.0
# cdli-ctl: the operator's terminal tool (docs/dashboard.md).
find_package(nlohmann_json REQUIRED)
add_executable(cdli-ctl ctl_main.cpp)
target_link_libraries(cdli-ctl PRIVATE cdli_dashboard_api cdli_dds nlohmann_json::nlohmann_json)
cdli_host(cdli-ctl)
