# SPDX-License-Identifier: Apache-2.0
# Mechanics tests. Heavy ones take their case count from the environment so that the release
# build runs the full counts and the ASan (Debug) build a count that fits in seconds.
if(CDLI_SANITIZE)
  set(CDLI_OTD_ORACLE_CASES 10000)
  set(CDLI_OTD_MARGIN_CASES 100)
  set(CDLI_WS_VERTEX_CASES 2)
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
  # Unoptimized Eigen is ~50x slower: -O1 in the Debug (ASan) build keeps the oracles to
  # seconds; the sanitizers still instrument every access.
  if(CDLI_SANITIZE)
    target_compile_options(mech_${t} PRIVATE -O1)
  endif()
endforeach()
# The stretch test checks the DKP correction against the plant's cable model.
target_link_libraries(mech_test_kinematics PRIVATE cdli_plant)
target_link_libraries(mech_test_noalloc PRIVATE cdli_test_alloc)

# cdli-otd answers a hand-checked problem (W = [I 1 -1], h = 10: tau_7 - tau_6 >= 20 binds).
add_test(NAME mech.cdli_otd_tool COMMAND sh -c
  "echo '{\"W\":[[1,0,0,0,0,0,1,-1],[0,1,0,0,0,0,1,-1],[0,0,1,0,0,0,1,-1],[0,0,0,1,0,0,1,-1],[0,0,0,0,1,0,1,-1],[0,0,0,0,0,1,1,-1]],\"h\":[10,10,10,10,10,10],\"tau_min\":30,\"tau_max\":2000}' | $<TARGET_FILE:cdli-otd>")
set_tests_properties(mech.cdli_otd_tool PROPERTIES
  PASS_REGULAR_EXPRESSION "\"status\":\"ok\",\"tau\":\\[30\\.0[0-9]*,30\\.0,30\\.0,30\\.0,30\\.0,30\\.0[0-9]*,30\\.0,50\\.0")

# The full-grid proof of the shipped anchors (5 cm / 5 deg, both platforms; ~50 s in release,
# too slow under ASan, so release only). The shipped anchors do not meet the design wrench set
# (docs/mechanics.md): this runs as a regression guard, failing if any margin drops below the
# recorded worst case or any own-platform interference appears. Left-right pairs are reported by
# the tool but not guarded here (most sampled pairs interfere today).
if(NOT CDLI_SANITIZE)
  add_test(NAME mech.workspace_full_grid_regression
    COMMAND $<TARGET_FILE:cdli-workspace> --regression-min-margin -6412 --pairs 0 --adjacent 0)
  set_tests_properties(mech.workspace_full_grid_regression PROPERTIES TIMEOUT 300)
endif()
