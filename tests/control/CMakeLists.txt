# SPDX-License-Identifier: Apache-2.0
# Host control tests. Case counts are smaller under the sanitizers (CDLI_CONTROL_QUICK).
if(CDLI_SANITIZE)
  set(CDLI_CONTROL_QUICK 1)
else()
  set(CDLI_CONTROL_QUICK 0)
endif()

foreach(t test_platform_controller test_reel_link)
  add_executable(ctl_${t} ${t}.cpp)
  target_link_libraries(ctl_${t} PRIVATE cdli_control cdli_canport cdli_fw_core GTest::gtest_main)
  target_include_directories(ctl_${t} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/boards/linux
    ${CMAKE_SOURCE_DIR}/firmware)
  cdli_host(ctl_${t})
  if(CDLI_SANITIZE)
    target_compile_options(ctl_${t} PRIVATE -O1)
  endif()
  gtest_discover_tests(ctl_${t} DISCOVERY_TIMEOUT 60 TEST_PREFIX "control."
    PROPERTIES ENVIRONMENT
    "CDLI_CONTROL_QUICK=${CDLI_CONTROL_QUICK};CYCLONEDDS_URI=file://${CMAKE_SOURCE_DIR}/scripts/cyclonedds-loopback.xml")
endforeach()

# Against the real reel firmware (fw::ReelController on the fake HAL and the reel plant).
if(TARGET cdli_plant)
  foreach(t test_sequencer test_machine_controller)
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${t}.cpp)
      add_executable(ctl_${t} ${t}.cpp)
      target_link_libraries(ctl_${t} PRIVATE cdli_control cdli_fw_core cdli_plant cdli_canport GTest::gtest_main)
      target_include_directories(ctl_${t} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/boards/linux
        ${CMAKE_SOURCE_DIR}/tests/firmware)
      cdli_host(ctl_${t})
      if(CDLI_SANITIZE)
        target_compile_options(ctl_${t} PRIVATE -O1)
      endif()
      gtest_discover_tests(ctl_${t} DISCOVERY_TIMEOUT 60 TEST_PREFIX "control."
        PROPERTIES ENVIRONMENT
        "CDLI_CONTROL_QUICK=${CDLI_CONTROL_QUICK};CYCLONEDDS_URI=file://${CMAKE_SOURCE_DIR}/scripts/cyclonedds-loopback.xml")
    endif()
  endforeach()
endif()
# The no-allocation tests count through the shared counter (tests/support).
foreach(t ctl_test_platform_controller ctl_test_machine_controller)
  if(TARGET ${t})
    target_link_libraries(${t} PRIVATE cdli_test_alloc)
  endif()
endforeach()
