# SPDX-License-Identifier: Apache-2.0
# cdli_mechanics: geometry, IKP/DKP, OTD, compensation, interference, workspace. Usable alone.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)

add_library(cdli_mechanics STATIC
  src/geometry.cpp
  src/kinematics.cpp
  src/otd.cpp
  src/compensation.cpp
  src/interference.cpp
  src/workspace.cpp
)
target_include_directories(cdli_mechanics PUBLIC include)
target_link_libraries(cdli_mechanics PUBLIC Eigen3::Eigen PRIVATE yaml-cpp)
target_compile_definitions(cdli_mechanics PRIVATE
  CDLI_MECH_DEFAULT_CONFIG="${CMAKE_SOURCE_DIR}/host/config/cdli.yaml")
cdli_host(cdli_mechanics)
# Unoptimized Eigen is ~50x slower; -O1 in the sanitizer (Debug) build keeps the oracle tests to
# seconds while ASan and UBSan still instrument every access (Eigen's asserts stay on).
if(CDLI_SANITIZE)
  target_compile_options(cdli_mechanics PRIVATE -O1)
endif()
