# SPDX-License-Identifier: Apache-2.0
include(GoogleTest)
add_subdirectory(common)
add_subdirectory(tools)
add_subdirectory(can)
add_subdirectory(firmware)
add_subdirectory(reel)
add_subdirectory(fuzz)
add_subdirectory(bench)
add_subdirectory(haptics)
add_subdirectory(mechanics)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/control/CMakeLists.txt AND TARGET cdli_control)
  add_subdirectory(control)
endif()
add_subdirectory(rt)
add_subdirectory(dds)

# The mechanism in software (the simulator issue); last, so that it sees every host library.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/sim/CMakeLists.txt)
  add_subdirectory(sim)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/sil/CMakeLists.txt)
  add_subdirectory(sil)
endif()

# The VEM stand-in (the simulator issue).
if(TARGET cdli_vem AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/vem/CMakeLists.txt)
  add_subdirectory(vem)
endif()
