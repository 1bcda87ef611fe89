# SPDX-License-Identifier: Apache-2.0
# cdli_haptics: contact sets and their DDS types, contact geometry and selection, FOP, HDR,
# hybrid control, passivity, washout, the VEM watchdog, the per-foot cycle, the gait loader.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(CycloneDDS 0.10 REQUIRED)

idlc_generate(TARGET cdli_contact_idl FILES ${CMAKE_SOURCE_DIR}/host/idl/ContactSet.idl WARNINGS no-implicit-extensibility)

add_library(cdli_haptics STATIC
  src/contact_set.cpp
  src/contact_geometry.cpp
  src/fop.cpp
  src/hdr.cpp
  src/hybrid_control.cpp
  src/passivity.cpp
  src/washout.cpp
  src/vem_watchdog.cpp
  src/foot_cycle.cpp
  src/contact_dds.cpp
  src/gait.cpp
  src/gait_replay.cpp
)
target_include_directories(cdli_haptics PUBLIC include)
# The generated ContactSet.h as a system header: it is idlc's, not ours to lint.
target_include_directories(cdli_haptics SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(cdli_haptics PUBLIC Eigen3::Eigen cdli_contact_idl CycloneDDS::ddsc PRIVATE cdli_dds_partition)
cdli_host(cdli_haptics)
