# SPDX-License-Identifier: Apache-2.0
# cdli_control: the host's 1 kHz cycle of both platforms (PlatformController, MachineController),
# the host side of the reel buses (ReelLink) and the boot-to-active sequence of the reels.
add_library(cdli_control STATIC
  src/reel_link.cpp
  src/sequencer.cpp
  src/platform_controller.cpp
  src/machine_controller.cpp
)
target_include_directories(cdli_control PUBLIC include)
target_link_libraries(cdli_control PUBLIC cdli_mechanics cdli_haptics cdli_common)
cdli_host(cdli_control)
# Dense Eigen at -O0 under the sanitizers is slow; -O1 keeps every access instrumented.
if(CDLI_SANITIZE)
  target_compile_options(cdli_control PRIVATE -O1)
endif()
