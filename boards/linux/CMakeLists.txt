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

# The Linux board of the reel firmware and the cdli-reel executable.
if(TARGET cdli_plant)
  add_library(cdli_linux_board STATIC reel/linux_board.cpp)
  target_include_directories(cdli_linux_board PUBLIC .)
  target_link_libraries(cdli_linux_board PUBLIC cdli_canport cdli_fw_core cdli_plant rt)
  find_package(Threads REQUIRED)
  target_link_libraries(cdli_linux_board PUBLIC Threads::Threads)

  # Replaces operator new/delete and wraps malloc & co.: a program that links it can prove (or
  # enforce) that nothing allocates after init.
  add_library(cdli_alloc_guard OBJECT reel/alloc_guard.cpp)
  target_include_directories(cdli_alloc_guard PUBLIC .)
  set(CDLI_ALLOC_WRAP -Wl,--wrap=malloc -Wl,--wrap=calloc -Wl,--wrap=realloc -Wl,--wrap=free CACHE INTERNAL "")

  add_executable(cdli-reel reel/reel_main.cpp $<TARGET_OBJECTS:cdli_alloc_guard>)
  target_link_libraries(cdli-reel PRIVATE cdli_linux_board)
  target_link_options(cdli-reel PRIVATE ${CDLI_ALLOC_WRAP})
endif()
