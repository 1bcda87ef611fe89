# SPDX-License-Identifier: Apache-2.0
# Project-wide warning policy and the freestanding subset for firmware/ and common/.

set(CDLI_WARNINGS -Wall -Wextra -Wconversion -Wshadow -Werror)
# Freestanding subset: what firmware/ and common/ compile with on every target.
set(CDLI_FREESTANDING_FLAGS -fno-exceptions -fno-rtti -fno-threadsafe-statics)

add_compile_options(${CDLI_WARNINGS})

if(CDLI_SANITIZE OR CDLI_FUZZ)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(CDLI_FUZZ)
  # Coverage instrumentation for every library the fuzz target links.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

# Firmware-side code: C++17, no exceptions, no RTTI.
function(cdli_freestanding target)
  target_compile_features(${target} PUBLIC cxx_std_17)
  target_compile_options(${target} PRIVATE ${CDLI_FREESTANDING_FLAGS})
endfunction()

# Host-side code: C++20.
function(cdli_host target)
  target_compile_features(${target} PUBLIC cxx_std_20)
endfunction()
