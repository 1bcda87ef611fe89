# SPDX-License-Identifier: Apache-2.0
add_library(cdli_common STATIC
  src/crc.cpp
  src/codec.cpp
  src/e2e.cpp
  src/receive.cpp
)
target_include_directories(cdli_common PUBLIC include)
cdli_freestanding(cdli_common)

# The reel plant model: shared by the firmware tests and the host simulator; freestanding so
# the same cases can run on the target.
file(GLOB CDLI_PLANT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/plant/*.cpp)
if(CDLI_PLANT_SOURCES)
  add_library(cdli_plant STATIC ${CDLI_PLANT_SOURCES})
  target_include_directories(cdli_plant PUBLIC include)
  cdli_freestanding(cdli_plant)
endif()
