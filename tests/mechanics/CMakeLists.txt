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

# cdli-otd answers a hand-checked problem (W = [I 1 -1], h = 10: tau_i = 10 - tau_6 + tau_7, so the
# polygon in (tau_6, tau_7) is the triangle (30, 50), (30, 2000), (1980, 2000); the optimum is its
# vertex (30, 50) with the six others at 30; the margin is 1950 / 3 = 650 N). The 7 bounds active
# at one vertex leave rounding in the last digit (1e-14 N) on some of them: accepted below 1e-11 N.
set(T30 "30\\.0(0000000000[0-9]*)?")
set(T50 "(50\\.00000000000[0-9]*|50\\.0|49\\.99999999999[0-9]*)")  # CMake regex: at most 9 groups
add_test(NAME mech.cdli_otd_tool COMMAND sh -c
  "echo '{\"W\":[[1,0,0,0,0,0,1,-1],[0,1,0,0,0,0,1,-1],[0,0,1,0,0,0,1,-1],[0,0,0,1,0,0,1,-1],[0,0,0,0,1,0,1,-1],[0,0,0,0,0,1,1,-1]],\"h\":[10,10,10,10,10,10],\"tau_min\":30,\"tau_max\":2000}' | $<TARGET_FILE:cdli-otd>")
set_tests_properties(mech.cdli_otd_tool PROPERTIES PASS_REGULAR_EXPRESSION
  "\"margin_N\":(650\\.0|649\\.99999999)[0-9]*,\"scale\":1\\.0,\"status\":\"ok\",\"tau\":\\[${T30},${T30},${T30},${T30},${T30},${T30},${T30},${T50}\\],\"vertices\":3}")

# The proof of what docs/mechanics.md claims for the shipped anchors: the 67 kg walker's loads
# (push 1.2 BW, shear 0.3 BW, CoP along the foot, free moment, the platform's inertia) over the
# workspace centre region (x +-0.5, y +-0.15, z 0.5-1.0 m, +-10 deg), on the 5 cm / 5 deg grid
# with its corners, both platforms: every pose wrench-feasible and free of own interference
# (cable-cable, cable-platform, cable-leg); the tool exits 1 on any bad sample. Left-right pairs
# are not claimed (docs: NOT MET) and not sampled here. Release: the full grid (~10 s); ASan: a
# coarse grid of the same claim, so the tool itself runs under the sanitizers.
set(CDLI_WS_CLAIM --walker-kg 67 --vertical-bw 1.2 --ws-shrink 0.5 --tilt-deg 10 --pairs 0 --adjacent 0)
if(NOT CDLI_SANITIZE)
  add_test(NAME mech.workspace_claim_full_grid COMMAND $<TARGET_FILE:cdli-workspace> ${CDLI_WS_CLAIM})
  set_tests_properties(mech.workspace_claim_full_grid PROPERTIES TIMEOUT 300 FAIL_REGULAR_EXPRESSION "result: FAIL")
else()
  add_test(NAME mech.workspace_claim_coarse
    COMMAND $<TARGET_FILE:cdli-workspace> ${CDLI_WS_CLAIM} --step-m 0.25 --step-deg 10 --threads 2)
  set_tests_properties(mech.workspace_claim_coarse PROPERTIES TIMEOUT 300 FAIL_REGULAR_EXPRESSION "result: FAIL")
endif()
# The full design set (100 kg, 1.3 BW) over the whole workspace at +-15 deg is NOT met by the
# shipped anchors (docs/mechanics.md): on a coarse grid the tool must report infeasible poses and
# exit 1. This fails if the tool stops detecting them, or once a design meets the spec (then make
# that the claim above).
add_test(NAME mech.workspace_full_design_set_not_met
  COMMAND $<TARGET_FILE:cdli-workspace> --step-m 0.5 --step-deg 15 --pairs 0 --adjacent 0 --threads 2)
set_tests_properties(mech.workspace_full_design_set_not_met PROPERTIES WILL_FAIL TRUE TIMEOUT 300)
