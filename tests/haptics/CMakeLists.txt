# SPDX-License-Identifier: Apache-2.0
# Haptics tests. The oracle comparisons take their case count from the environment so that
# the ASan (Debug) build stays within seconds.
if(CDLI_SANITIZE)
  set(CDLI_FOP_ORACLE_CASES 120)
  set(CDLI_HAP_QUICK 1)
else()
  set(CDLI_FOP_ORACLE_CASES 600)
  set(CDLI_HAP_QUICK 0)
endif()

set(CDLI_GAIT_FILE ${CMAKE_SOURCE_DIR}/../shared/data/gait/opensim_subject01_walk_grf.mot)

foreach(t test_fop test_gait test_geometry_hdr test_stability test_cycle)
  add_executable(hap_${t} ${t}.cpp)
  target_link_libraries(hap_${t} PRIVATE cdli_haptics GTest::gtest_main ${CMAKE_DL_LIBS})
  target_compile_definitions(hap_${t} PRIVATE CDLI_GAIT_FILE="${CDLI_GAIT_FILE}")
  cdli_host(hap_${t})
  gtest_discover_tests(hap_${t} DISCOVERY_TIMEOUT 60 TEST_PREFIX "haptics."
    PROPERTIES ENVIRONMENT
    "CDLI_FOP_ORACLE_CASES=${CDLI_FOP_ORACLE_CASES};CDLI_HAP_QUICK=${CDLI_HAP_QUICK};CYCLONEDDS_URI=file://${CMAKE_SOURCE_DIR}/scripts/cyclonedds-loopback.xml")
  # Dense Eigen at -O0 under ASan is slow; -O1 keeps every access instrumented.
  if(CDLI_SANITIZE)
    target_compile_options(hap_${t} PRIVATE -O1)
  endif()
endforeach()
target_link_libraries(hap_test_cycle PRIVATE cdli_test_alloc)
