# SPDX-License-Identifier: Apache-2.0
# What both Cortex-M4F trees (boards/stm32g474, boards/qemu-m4) share: the project's warning and
# freestanding flags, the firmware core and common/ built for the target, and the link rules that
# prove the image allocates nothing. Included by each board's top-level CMakeLists.txt; the host
# tree never includes it.
get_filename_component(CDLI_ROOT ${CMAKE_CURRENT_LIST_DIR}/.. ABSOLUTE)
include(${CDLI_ROOT}/cmake/flags.cmake)

set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
# -O2 rather than -Os: the loop's instruction count matters more than the few KB it costs.
set(CMAKE_CXX_FLAGS_RELEASE "-O2")
set(CMAKE_C_FLAGS_RELEASE "-O2")

# Every ARM object: freestanding, one section per function/object (so --gc-sections and the
# linker script can place them), and the per-function stack usage plus the call graph that
# scripts/firmware/stack.py combines into the worst-case stack.
add_compile_options(
  ${CDLI_FREESTANDING_FLAGS}
  -ffunction-sections -fdata-sections -fno-common
  -fno-math-errno  # no code reads errno: sqrtf becomes vsqrt.f32
  -fstack-usage -fcallgraph-info=su
  -g
)

# No heap, proven at link time: every allocator entry point is wrapped and no __wrap_ symbol is
# defined, so any reference to one is an undefined symbol and the link fails.
set(CDLI_ARM_NO_HEAP_WRAPS
  malloc calloc realloc _malloc_r _calloc_r _realloc_r _sbrk _sbrk_r
  _Znwj _Znaj _ZnwjRKSt9nothrow_t _ZnajRKSt9nothrow_t
  _ZnwjSt11align_val_t _ZnajSt11align_val_t
  _ZnwjSt11align_val_tRKSt9nothrow_t _ZnajSt11align_val_tRKSt9nothrow_t
)
# --emit-relocs keeps the relocations in the ELF (not in the BIN/HEX): stack.py tells a stored
# function address from a constant that merely looks like one.
set(CDLI_ARM_LINK_OPTIONS -nostartfiles -Wl,--gc-sections -Wl,--no-warn-rwx-segments -Wl,--emit-relocs)
foreach(sym IN LISTS CDLI_ARM_NO_HEAP_WRAPS)
  list(APPEND CDLI_ARM_LINK_OPTIONS -Wl,--wrap=${sym})
endforeach()

file(GLOB CDLI_ARM_CORE_SOURCES CONFIGURE_DEPENDS ${CDLI_ROOT}/firmware/core/*.cpp)
add_library(cdli_fw_core_arm STATIC
  ${CDLI_ARM_CORE_SOURCES}
  ${CDLI_ROOT}/common/src/crc.cpp
  ${CDLI_ROOT}/common/src/codec.cpp
  ${CDLI_ROOT}/common/src/e2e.cpp
  ${CDLI_ROOT}/common/src/receive.cpp
)
target_include_directories(cdli_fw_core_arm PUBLIC ${CDLI_ROOT}/firmware ${CDLI_ROOT}/common/include)
target_compile_features(cdli_fw_core_arm PUBLIC cxx_std_17)

# cdli_arm_image(<target> <linker script>): links the ELF with the no-heap rules and a map file,
# then writes the BIN and HEX images and the size report next to it.
function(cdli_arm_image target ldscript)
  set_target_properties(${target} PROPERTIES SUFFIX ".elf" LINK_DEPENDS ${ldscript})
  target_link_options(${target} PRIVATE ${CDLI_ARM_LINK_OPTIONS} -T${ldscript}
    -Wl,-Map=$<TARGET_FILE_DIR:${target}>/${target}.map -Wl,--cref)
  add_custom_command(TARGET ${target} POST_BUILD
    COMMAND ${CMAKE_OBJCOPY} -O binary $<TARGET_FILE:${target}> $<TARGET_FILE_DIR:${target}>/${target}.bin
    COMMAND ${CMAKE_OBJCOPY} -O ihex $<TARGET_FILE:${target}> $<TARGET_FILE_DIR:${target}>/${target}.hex
    COMMAND ${CMAKE_SIZE} -A -x $<TARGET_FILE:${target}> > $<TARGET_FILE_DIR:${target}>/${target}.size.txt
    COMMAND ${CMAKE_SIZE} -B $<TARGET_FILE:${target}> >> $<TARGET_FILE_DIR:${target}>/${target}.size.txt
    VERBATIM)
endfunction()
