# SPDX-License-Identifier: Apache-2.0
# cdli_vem: the VEM stand-in (scene from YAML, ODE collision of the foot boxes, contact sets with
# a deadband for the host's haptics) and cdli-vem-probe.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ODE REQUIRED IMPORTED_TARGET ode)

add_library(cdli_vem STATIC
  src/scene.cpp
  src/collision.cpp
  src/vem.cpp
  src/pose_source.cpp
)
target_include_directories(cdli_vem PUBLIC include)
target_link_libraries(cdli_vem PUBLIC cdli_haptics Eigen3::Eigen PRIVATE yaml-cpp PkgConfig::ODE)
target_compile_definitions(cdli_vem PUBLIC CDLI_SCENE_DIR="${CMAKE_SOURCE_DIR}/host/config/scenes")
cdli_host(cdli_vem)

add_executable(cdli-vem-probe src/vem_probe.cpp)
target_link_libraries(cdli-vem-probe PRIVATE cdli_vem)
cdli_host(cdli-vem-probe)

# cdli-vem: the VEM stand-in as a live-system process (docs/live.md), when the DDS side exists.
if(TARGET cdli_dds AND TARGET cdli_rt AND TARGET cdli_mechanics)
  add_executable(cdli-vem tools/cdli_vem.cpp)
  target_link_libraries(cdli-vem PRIVATE cdli_vem cdli_dds cdli_rt cdli_mechanics)
  cdli_host(cdli-vem)
endif()
