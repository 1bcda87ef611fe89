# SPDX-License-Identifier: Apache-2.0
# The host's real-time thread support: set-up, absolute-deadline timer, cycle statistics, the
# SPSC hand-over between the 1 kHz thread and the DDS thread.
find_package(Threads REQUIRED)
add_library(cdli_rt STATIC src/periodic.cpp)
target_include_directories(cdli_rt PUBLIC include)
target_link_libraries(cdli_rt PUBLIC Threads::Threads)
cdli_host(cdli_rt)

add_executable(cdli-rt-probe tools/cdli_rt_probe.cpp)
target_link_libraries(cdli-rt-probe PRIVATE cdli_rt)
cdli_host(cdli-rt-probe)
