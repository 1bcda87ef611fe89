# SPDX-License-Identifier: Apache-2.0
if(TARGET cdli_sim)
  add_executable(test_machine_plant test_machine_plant.cpp)
  target_link_libraries(test_machine_plant PRIVATE cdli_sim GTest::gtest_main)
  cdli_host(test_machine_plant)
  gtest_discover_tests(test_machine_plant PROPERTIES TIMEOUT 120)
endif()
