# SPDX-License-Identifier: Apache-2.0
# The shared allocation counter (an OBJECT library, so that its operator new always links in).
add_library(cdli_test_alloc OBJECT alloc_counter.cpp)
target_include_directories(cdli_test_alloc PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
cdli_host(cdli_test_alloc)
