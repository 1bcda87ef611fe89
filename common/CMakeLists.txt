# SPDX-License-Identifier: Apache-2.0
add_library(cdli_common STATIC
  src/crc.cpp
  src/codec.cpp
  src/e2e.cpp
  src/receive.cpp
)
target_include_directories(cdli_common PUBLIC include)
cdli_freestanding(cdli_common)
