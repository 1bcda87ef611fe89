# SPDX-License-Identifier: Apache-2.0
if(CDLI_BENCH)
  find_package(benchmark REQUIRED)
  add_executable(bench_protocol bench_protocol.cpp)
  target_link_libraries(bench_protocol PRIVATE cdli_common cdli_canport benchmark::benchmark)
  cdli_host(bench_protocol)
endif()
