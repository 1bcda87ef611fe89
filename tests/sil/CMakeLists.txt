# SPDX-License-Identifier: Apache-2.0
if(TARGET cdli_sil)
  add_executable(test_sil test_sil.cpp test_faults.cpp test_loop.cpp)
  target_link_libraries(test_sil PRIVATE cdli_sil GTest::gtest_main)
  cdli_host(test_sil)
  target_compile_definitions(test_sil PRIVATE
    CDLI_GAIT_FILE="${CMAKE_SOURCE_DIR}/../shared/data/gait/opensim_subject01_walk_grf.mot")
  if(CDLI_SANITIZE)
    target_compile_definitions(test_sil PRIVATE CDLI_SANITIZE=1)
  endif()
  gtest_discover_tests(test_sil PROPERTIES TIMEOUT 300)
endif()
