// SPDX-License-Identifier: Apache-2.0
#include "core/param_store.hpp"
#include "fake_hal.hpp"
#include "fwtest.hpp"

using namespace cdli::fw;
using cdli::fwtest::FakeStorage;

namespace {
struct Block {
  float a;
  float b;
  std::uint32_t c;
};
std::uint8_t* bytes(Block& b) {
  return reinterpret_cast<std::uint8_t*>(&b);
}
}  // namespace

FWTEST(Crc32, CheckValueOf123456789) {
  const std::uint8_t s[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  FW_EXPECT_EQ(crc32(s, sizeof(s)), 0xCBF43926U);
}

FWTEST(ParamStore, EmptyStorageHasNoValidCopyAndLeavesDefaults) {
  FakeStorage st;
  ParamStore ps(st, 3U);
  Block b{1.0F, 2.0F, 3U};
  FW_EXPECT_EQ(static_cast<int>(ps.load(bytes(b), sizeof(b))), static_cast<int>(LoadResult::kNoValidCopy));
  FW_EXPECT_EQ(b.c, 3U);
}

FWTEST(ParamStore, SaveThenLoadRoundTripsAndAlternatesCopies) {
  FakeStorage st;
  ParamStore ps(st, 3U);
  Block b{1.5F, -2.0F, 42U};
  FW_ASSERT(ps.save(bytes(b), sizeof(b)));
  b.c = 43U;
  FW_ASSERT(ps.save(bytes(b), sizeof(b)));
  ParamStore fresh(st, 3U);
  Block out{};
  const LoadResult r = fresh.load(bytes(out), sizeof(out));
  FW_EXPECT_EQ(static_cast<int>(r), static_cast<int>(LoadResult::kLoadedCopyB));
  FW_EXPECT_EQ(out.c, 43U);
  FW_EXPECT_NEAR(out.a, 1.5F, 0.0F);
}

FWTEST(ParamStore, CorruptNewestCopyFallsBackToTheOlderOne) {
  FakeStorage st;
  ParamStore ps(st, 3U);
  Block b{1.0F, 1.0F, 1U};
  FW_ASSERT(ps.save(bytes(b), sizeof(b)));  // copy A, seq 1
  b.c = 2U;
  FW_ASSERT(ps.save(bytes(b), sizeof(b)));                                    // copy B, seq 2
  st.bytes[FakeStorage::kSize / 2U + ParamStore::kHeaderSize + 1U] ^= 0x40U;  // a flipped bit in B
  ParamStore fresh(st, 3U);
  Block out{};
  FW_EXPECT_EQ(static_cast<int>(fresh.load(bytes(out), sizeof(out))), static_cast<int>(LoadResult::kLoadedCopyA));
  FW_EXPECT_EQ(out.c, 1U);
}

FWTEST(ParamStore, VersionMismatchKeepsDefaults) {
  FakeStorage st;
  ParamStore old_layout(st, 2U);
  Block b{1.0F, 1.0F, 7U};
  FW_ASSERT(old_layout.save(bytes(b), sizeof(b)));
  ParamStore current(st, 3U);
  Block out{9.0F, 9.0F, 9U};
  FW_EXPECT_EQ(static_cast<int>(current.load(bytes(out), sizeof(out))), static_cast<int>(LoadResult::kVersionMismatch));
  FW_EXPECT_EQ(out.c, 9U);
}

FWTEST(ParamStore, FailedWriteReportsFalseAndTheOldCopySurvives) {
  FakeStorage st;
  ParamStore ps(st, 3U);
  Block b{1.0F, 1.0F, 1U};
  FW_ASSERT(ps.save(bytes(b), sizeof(b)));
  st.fail_writes = true;
  b.c = 2U;
  FW_EXPECT(!ps.save(bytes(b), sizeof(b)));
  st.fail_writes = false;
  ParamStore fresh(st, 3U);
  Block out{};
  (void)fresh.load(bytes(out), sizeof(out));
  FW_EXPECT_EQ(out.c, 1U);
}

FWTEST(ParamStore, SequenceWrapStillPicksTheNewestCopy) {
  // 65 540 saves take the 16-bit sequence through its wrap; after each, a fresh load must find
  // the value just saved.
  FakeStorage st;
  ParamStore ps(st, 3U);
  Block b{0.0F, 0.0F, 0U};
  std::uint32_t bad = 0U;
  for (std::uint32_t i = 0U; i < 65540U; ++i) {
    b.c = i;
    if (!ps.save(bytes(b), sizeof(b))) {
      ++bad;
      continue;
    }
    if (i >= 65530U) {
      ParamStore fresh(st, 3U);
      Block out{};
      (void)fresh.load(bytes(out), sizeof(out));
      if (out.c != i) ++bad;
    }
  }
  FW_EXPECT_EQ(bad, 0U);
  FW_EXPECT_EQ(ps.sequence(), 65540U & 0xFFFFU);
}
