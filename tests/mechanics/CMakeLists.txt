# SPDX-License-Identifier: Apache-2.0
# Mechanics tests. Heavy ones take their case count from the environment so that the release
# build runs the full counts and the ASan (Debug) build a count that fits in seconds.
if(CDLI_SANITIZE)
  set(CDLI_OTD_ORACLE_CASES 20000)
  set(CDLI_OTD_MARGIN_CASES 300)
  set(CDLI_WS_VERTEX_CASES 4)
else()
  set(CDLI_OTD_ORACLE_CASES 100000)
  set(CDLI_OTD_MARGIN_CASES 5000)
  set(CDLI_WS_VERTEX_CASES 40)
endif()

foreach(t test_geometry test_kinematics test_otd test_compensation test_workspace test_noalloc)
  add_executable(mech_${t} ${t}.cpp)
  target_link_libraries(mech_${t} PRIVATE cdli_mechanics GTest::gtest_main ${CMAKE_DL_LIBS})
  cdli_host(mech_${t})
  gtest_discover_tests(mech_${t} DISCOVERY_TIMEOUT 60 TEST_PREFIX "mech."
    PROPERTIES ENVIRONMENT
    "CDLI_OTD_ORACLE_CASES=${CDLI_OTD_ORACLE_CASES};CDLI_OTD_MARGIN_CASES=${CDLI_OTD_MARGIN_CASES};CDLI_WS_VERTEX_CASES=${CDLI_WS_VERTEX_CASES}")
endforeach()
# The oracle's KKT solves are plain loops: optimize them in the Debug (ASan) build as well, so
# that its case count can stay high; sanitizers still instrument every access.
if(CDLI_SANITIZE)
  target_compile_options(mech_test_otd PRIVATE -O1)
endif()
