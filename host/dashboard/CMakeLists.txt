# SPDX-License-Identifier: Apache-2.0
# cdli-dashboard: the operator's safety page (docs/dashboard.md) and its bundled web page.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(nlohmann_json REQUIRED)

add_library(cdli_dashboard_api STATIC src/api.cpp)
target_include_directories(cdli_dashboard_api PUBLIC include)
target_link_libraries(cdli_dashboard_api PUBLIC cdli_dds cdli_common PRIVATE nlohmann_json::nlohmann_json)
cdli_host(cdli_dashboard_api)

# The page: plain HTML/JS plus Three.js from npm, bundled by esbuild at build time. `npm ci`
# runs once (it needs the npm registry the first time); afterwards the bundle builds offline.
set(CDLI_WEB_SRC ${CMAKE_CURRENT_SOURCE_DIR}/web)
set(CDLI_WEB_OUT ${CMAKE_CURRENT_BINARY_DIR}/web)
find_program(CDLI_NPM npm REQUIRED)
add_custom_command(
  OUTPUT ${CDLI_WEB_SRC}/node_modules/.package-lock.json
  COMMAND ${CDLI_NPM} ci --no-audit --no-fund --loglevel=error
  DEPENDS ${CDLI_WEB_SRC}/package.json ${CDLI_WEB_SRC}/package-lock.json
  WORKING_DIRECTORY ${CDLI_WEB_SRC}
  COMMENT "dashboard: npm ci (three, esbuild, playwright-core)")
# Two bundles: the page itself (small, first) and the 3D view with Three.js (loaded later).
add_custom_command(
  OUTPUT ${CDLI_WEB_OUT}/app.js ${CDLI_WEB_OUT}/view3d.js ${CDLI_WEB_OUT}/index.html ${CDLI_WEB_OUT}/style.css
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CDLI_WEB_OUT}
  COMMAND ${CDLI_WEB_SRC}/node_modules/.bin/esbuild ${CDLI_WEB_SRC}/src/app.js --bundle --minify --format=iife
          --target=es2020 --log-level=warning --outfile=${CDLI_WEB_OUT}/app.js
  COMMAND ${CDLI_WEB_SRC}/node_modules/.bin/esbuild ${CDLI_WEB_SRC}/src/view3d.js --bundle --minify --format=iife
          --target=es2020 --log-level=warning --outfile=${CDLI_WEB_OUT}/view3d.js
  COMMAND ${CMAKE_COMMAND} -E copy ${CDLI_WEB_SRC}/src/index.html ${CDLI_WEB_SRC}/src/style.css ${CDLI_WEB_OUT}/
  DEPENDS ${CDLI_WEB_SRC}/node_modules/.package-lock.json ${CDLI_WEB_SRC}/src/app.js ${CDLI_WEB_SRC}/src/view3d.js
          ${CDLI_WEB_SRC}/src/index.html ${CDLI_WEB_SRC}/src/style.css
  COMMENT "dashboard: bundling the page with esbuild")
add_custom_target(dashboard-web ALL DEPENDS ${CDLI_WEB_OUT}/app.js ${CDLI_WEB_OUT}/view3d.js ${CDLI_WEB_OUT}/index.html
                                          ${CDLI_WEB_OUT}/style.css)

add_executable(cdli-dashboard src/dashboard_main.cpp)
target_link_libraries(cdli-dashboard PRIVATE cdli_dashboard_api cdli_haptics cdli_canport PkgConfig::HTTPLIB)
target_compile_definitions(cdli-dashboard PRIVATE CDLI_DASHBOARD_WEB_DIR="${CDLI_WEB_OUT}")
add_dependencies(cdli-dashboard dashboard-web)
cdli_host(cdli-dashboard)
