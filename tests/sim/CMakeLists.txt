# SPDX-License-Identifier: Apache-2.0
if(TARGET cdli_sim)
  add_executable(test_machine_plant test_machine_plant.cpp)
  target_link_libraries(test_machine_plant PRIVATE cdli_sim GTest::gtest_main)
  cdli_host(test_machine_plant)
  gtest_discover_tests(test_machine_plant PROPERTIES TIMEOUT 120)
endif()

# The walker and its gait sources (tests/sim/test_walker.cpp).
if(TARGET cdli_sim)
  add_executable(test_walker test_walker.cpp)
  target_link_libraries(test_walker PRIVATE cdli_sim GTest::gtest_main cdli_test_alloc)
  target_compile_definitions(test_walker PRIVATE
    CDLI_GAIT_FILE="${CMAKE_SOURCE_DIR}/../shared/data/gait/opensim_subject01_walk_grf.mot")
  cdli_host(test_walker)
  if(CDLI_SANITIZE)
    target_compile_options(test_walker PRIVATE -O1)
    set(CDLI_WALKER_QUICK 1)
  else()
    set(CDLI_WALKER_QUICK 0)
  endif()
  gtest_discover_tests(test_walker TEST_PREFIX "sim." DISCOVERY_TIMEOUT 60
    PROPERTIES TIMEOUT 120 ENVIRONMENT "CDLI_WALKER_QUICK=${CDLI_WALKER_QUICK}")
endif()
