// SPDX-License-Identifier: Apache-2.0
#pragma once
// The shared allocation counter (tests/support, linked as cdli_test_alloc) under the names the
// control tests use.
#include "../support/alloc_counter.hpp"

namespace cdli::control::testing {
using cdli::testing::g_allocs;
using cdli::testing::g_counting;
}  // namespace cdli::control::testing
