// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include "busload.hpp"

using namespace cdli::tools;

// Bit counts worked out by hand from the frame formats (ISO 11898-1:2015), not by the tool's
// formula. Worst-case stuffing: one stuff bit per 4 bits after the first in the stuffed region.

TEST(BusLoadBits, ClassicEightByteFrameIs135BitsWorstCase) {
  // SOF 1 + ID 11 + RTR 1 + IDE 1 + r0 1 + DLC 4 + data 64 + CRC 15 = 98 stuffed bits,
  // floor(97 / 4) = 24 stuff bits, + CRC delim 1 + ACK 1 + ACK delim 1 + EOF 7 + IFS 3 = 13.
  // 98 + 24 + 13 = 135 (the figure of Davis et al., "CAN schedulability analysis", 2007).
  const FrameBits b = worst_case_bits(8, false, false);
  EXPECT_EQ(b.nominal, 135U);
  EXPECT_EQ(b.data, 0U);
}

TEST(BusLoadBits, ClassicEmptyFrameIs47PlusStuffing) {
  // 34 stuffed bits -> floor(33 / 4) = 8 stuff bits; 34 + 8 + 13 = 55.
  EXPECT_EQ(worst_case_bits(0, false, false).nominal, 55U);
}

TEST(BusLoadBits, Fd24ByteFrameWithBrsIs34NominalPlus278DataBits) {
  // Nominal: SOF 1, ID 11, RRS 1, IDE 1, FDF 1, res 1, BRS 1 = 17, at most floor(16/4) = 4 stuff
  // bits among them, and the tail CRC delim 1 + ACK 1 + ACK delim 1 + EOF 7 + IFS 3 = 13:
  // 17 + 4 + 13 = 34.
  // Data phase: ESI 1 + DLC 4 + 24 * 8 = 197 bits; dynamic stuffing over SOF..data (17 + 197 =
  // 214 bits) at most floor(213 / 4) = 53, of which 4 were charged above: 49.
  // Stuff count 4 + CRC-21 + 7 fixed stuff bits (one before, one after each 4 of the 25) = 32.
  // 197 + 49 + 32 = 278.
  const FrameBits b = worst_case_bits(24, true, true);
  EXPECT_EQ(b.nominal, 34U);
  EXPECT_EQ(b.data, 278U);
  // 34 us + 278 / 5 Mbit/s = 34 + 55.6 = 89.6 us
  EXPECT_NEAR(frame_time_s(b, BitRates{}), 89.6e-6, 1e-12);
}

TEST(BusLoadBits, Fd64ByteFrameWithBrs) {
  // Data: 5 + 512 = 517; stuffing floor((17 + 517 - 1) / 4) = 133 - 4 = 129;
  // 4 + 21 + 7 = 32; 517 + 129 + 32 = 678.
  const FrameBits b = worst_case_bits(64, true, true);
  EXPECT_EQ(b.nominal, 34U);
  EXPECT_EQ(b.data, 678U);
}

TEST(BusLoadBits, Fd16ByteFrameUsesCrc17) {
  // Data: 5 + 128 = 133; stuffing floor((17 + 133 - 1) / 4) = 37 - 4 = 33;
  // 4 + 17 + 6 fixed stuff bits (one before, one after each 4 of the 21) = 27; 133 + 33 + 27 = 193.
  EXPECT_EQ(worst_case_bits(16, true, true).data, 193U);
}

TEST(BusLoadBits, FdWithoutBrsSendsEverythingAtTheNominalRate) {
  const FrameBits b = worst_case_bits(24, true, false);
  EXPECT_EQ(b.nominal, 34U + 278U);
  EXPECT_EQ(b.data, 0U);
}

TEST(BusLoad, ShippedScheduleIsWithin60PercentOnEveryBus) {
  const auto loads = bus_loads(kShippedLayout);
  ASSERT_EQ(loads.size(), 2U);
  for (const auto& b : loads) {
    EXPECT_LE(b.load, kMaxBusLoad) << b.bus;
    EXPECT_GT(b.load, 0.30) << b.bus << ": implausibly low, is traffic missing?";
  }
}

TEST(BusLoad, OneEightReelBusExceedsTheBudgetSoTheToolChoosesTwoBuses) {
  EXPECT_GT(max_load(bus_loads(kLayouts[0])), kMaxBusLoad);
  const BusLayout* chosen = choose_layout();
  ASSERT_NE(chosen, nullptr);
  EXPECT_EQ(chosen, &kShippedLayout);
}

TEST(BusLoad, StatusTrafficMatchesAHandSum) {
  // Per 4-reel bus: 4 x 1000 ReelStatus frames of 16 bytes, each 34 us + 193 / 5 us = 72.6 us.
  const auto loads = bus_loads(kShippedLayout);
  for (const auto& line : loads[0].lines) {
    if (line.msg == cdli::protocol::MsgId::ReelStatus) {
      EXPECT_NEAR(line.load, 4000.0 * 72.6e-6, 1e-9);
    }
    if (line.msg == cdli::protocol::MsgId::TensionSetpoints) {
      EXPECT_NEAR(line.load, 1000.0 * 89.6e-6, 1e-9);
    }
  }
}
