# SPDX-License-Identifier: Apache-2.0
# VEM stand-in tests: scene loading, ODE collision and point selection, the deadband and the
# publishing logic. Random-case counts come from CDLI_VEM_CASES so the ASan build stays quick.
if(CDLI_SANITIZE)
  set(CDLI_VEM_CASES 60)
else()
  set(CDLI_VEM_CASES 400)
endif()

foreach(t test_scene test_collision test_vem)
  add_executable(vem_${t} ${t}.cpp)
  target_link_libraries(vem_${t} PRIVATE cdli_vem GTest::gtest_main ${CMAKE_DL_LIBS})
  cdli_host(vem_${t})
  gtest_discover_tests(vem_${t} DISCOVERY_TIMEOUT 60 TEST_PREFIX "vem."
    PROPERTIES ENVIRONMENT
    "CDLI_VEM_CASES=${CDLI_VEM_CASES};CYCLONEDDS_URI=file://${CMAKE_SOURCE_DIR}/scripts/cyclonedds-loopback.xml")
  if(CDLI_SANITIZE)
    target_compile_options(vem_${t} PRIVATE -O1)
  endif()
endforeach()
target_link_libraries(vem_test_vem PRIVATE cdli_test_alloc)
