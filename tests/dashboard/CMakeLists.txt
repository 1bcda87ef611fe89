# SPDX-License-Identifier: Apache-2.0
# The dashboard: request validation, JSON and token handling (unit tests, also under the
# sanitizers), and the page in a real headless Chromium against a running system.
find_package(nlohmann_json REQUIRED)
add_executable(test_dashboard_api test_dashboard_api.cpp)
target_link_libraries(test_dashboard_api PRIVATE cdli_dashboard_api nlohmann_json::nlohmann_json GTest::gtest_main)
cdli_host(test_dashboard_api)
gtest_discover_tests(test_dashboard_api TEST_PREFIX "dashboard." PROPERTIES TIMEOUT 60)

# 17 real-time processes, a browser and the dashboard on 2 cores: a release-build test (under
# ASan the reels cannot keep 1 kHz, as for the bridge's live test), run alone.
if(CDLI_SANITIZE OR NOT TARGET cdli-bridge OR NOT TARGET cdli-reel OR NOT TARGET cdli-ctl)
  return()
endif()
add_executable(dash-hil-plant dash_hil_plant.cpp)
target_link_libraries(dash-hil-plant PRIVATE cdli_plant cdli_canport rt)
cdli_host(dash-hil-plant)
add_executable(dash-can-observer dash_can_observer.cpp)
target_link_libraries(dash-can-observer PRIVATE cdli_canport cdli_common)
cdli_host(dash-can-observer)
# The live system's provisioning (host/live) when it is built; else cdli-reel's own.
set(CDLI_DASH_PROVISION "")
if(TARGET cdli_live)
  add_executable(dash-provision dash_provision.cpp)
  target_link_libraries(dash-provision PRIVATE cdli_live)
  cdli_host(dash-provision)
  set(CDLI_DASH_PROVISION "$<TARGET_FILE:dash-provision>")
endif()
find_program(CDLI_NODE node REQUIRED)
# The test's screenshots go to the build tree; -DCDLI_UPDATE_SCREENSHOTS=ON writes the ones in
# docs/ instead (a test run must not change the source tree).
option(CDLI_UPDATE_SCREENSHOTS "The browser test rewrites docs/dashboard-*.png" OFF)
if(CDLI_UPDATE_SCREENSHOTS)
  set(CDLI_SCREENSHOT_DIR ${CMAKE_SOURCE_DIR}/docs)
else()
  set(CDLI_SCREENSHOT_DIR ${CMAKE_CURRENT_BINARY_DIR})
endif()
add_test(NAME dashboard.BrowserLiveSystem COMMAND ${CDLI_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/browser_test.js)
set_tests_properties(dashboard.BrowserLiveSystem PROPERTIES TIMEOUT 240 RUN_SERIAL TRUE ENVIRONMENT
  "CYCLONEDDS_URI=file://${CMAKE_SOURCE_DIR}/scripts/cyclonedds-loopback.xml;CDLI_REEL=$<TARGET_FILE:cdli-reel>;CDLI_BRIDGE=$<TARGET_FILE:cdli-bridge>;CDLI_DASHBOARD=$<TARGET_FILE:cdli-dashboard>;CDLI_CTL=$<TARGET_FILE:cdli-ctl>;CDLI_HIL_PLANT=$<TARGET_FILE:dash-hil-plant>;CDLI_OBSERVER=$<TARGET_FILE:dash-can-observer>;CDLI_PROVISION=${CDLI_DASH_PROVISION};CDLI_CONFIG=${CMAKE_SOURCE_DIR}/host/config/cdli.yaml;CDLI_DOCS=${CDLI_SCREENSHOT_DIR};CDLI_NODE_MODULES=${CMAKE_SOURCE_DIR}/host/dashboard/web/node_modules;CDLI_OUT=${CMAKE_CURRENT_BINARY_DIR}")
