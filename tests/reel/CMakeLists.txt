# SPDX-License-Identifier: Apache-2.0
# The reel firmware on the Linux board: allocation proof and cdli-reel as a process.
if(TARGET cdli-reel)
  add_executable(test_reel_alloc test_reel_alloc.cpp $<TARGET_OBJECTS:cdli_alloc_guard>)
  target_link_libraries(test_reel_alloc PRIVATE cdli_linux_board GTest::gtest_main)
  target_link_options(test_reel_alloc PRIVATE ${CDLI_ALLOC_WRAP})
  target_include_directories(test_reel_alloc PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  gtest_discover_tests(test_reel_alloc PROPERTIES TIMEOUT 60)

  add_executable(test_cdli_reel test_cdli_reel.cpp)
  target_link_libraries(test_cdli_reel PRIVATE cdli_canport GTest::gtest_main rt)
  target_include_directories(test_cdli_reel PRIVATE ${CMAKE_SOURCE_DIR}/boards/linux)
  target_include_directories(test_cdli_reel PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(test_cdli_reel PRIVATE CDLI_REEL_BIN="$<TARGET_FILE:cdli-reel>")
  cdli_host(test_cdli_reel)
  add_dependencies(test_cdli_reel cdli-reel)
  # One at a time: each spawns a real-time process and runs the host side at 1 kHz.
  gtest_discover_tests(test_cdli_reel PROPERTIES TIMEOUT 60 RUN_SERIAL TRUE)
endif()

if(TARGET cdli_plant)
  add_executable(test_sixteen_reels test_sixteen_reels.cpp)
  target_link_libraries(test_sixteen_reels PRIVATE cdli_fw_core cdli_plant cdli_canport GTest::gtest_main)
  target_include_directories(test_sixteen_reels PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/tests/firmware)
  cdli_host(test_sixteen_reels)
  gtest_discover_tests(test_sixteen_reels PROPERTIES TIMEOUT 120)
endif()
