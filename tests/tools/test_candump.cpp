// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include <random>

#include "candump.hpp"

using namespace cdli::tools;
using cdli::can::Frame;

TEST(Candump, ParsesCanUtilsClassicLine) {
  LogLine l;
  std::string err;
  ASSERT_TRUE(parse_candump("(1436509052.249713) vcan0 123#DEADBEEF", l, err)) << err;
  EXPECT_NEAR(l.timestamp_s, 1436509052.249713, 1e-6);
  EXPECT_EQ(l.iface, "vcan0");
  EXPECT_EQ(l.frame.id, 0x123U);
  EXPECT_EQ(l.frame.len, 4U);
  EXPECT_FALSE(l.frame.is_fd());
  EXPECT_EQ(l.frame.data[0], 0xDEU);
  EXPECT_EQ(l.frame.data[3], 0xEFU);
}

TEST(Candump, ParsesCanUtilsFdLineWithBrsFlag) {
  LogLine l;
  std::string err;
  ASSERT_TRUE(parse_candump("(0.000100) can1 010##1000102030405060708090A0B", l, err)) << err;
  EXPECT_TRUE(l.frame.is_fd());
  EXPECT_TRUE(l.frame.brs());
  EXPECT_EQ(l.frame.len, 12U);
  EXPECT_EQ(l.frame.data[11], 0x0BU);
}

TEST(Candump, FormatMatchesCanUtilsSpelling) {
  LogLine l;
  l.timestamp_s = 12.5;
  l.iface = "vcan0";
  l.frame.id = 0x7;
  l.frame.len = 2;
  l.frame.data[0] = 0xAB;
  l.frame.data[1] = 0x01;
  EXPECT_EQ(format_candump(l), "(12.500000) vcan0 007#AB01");
  l.frame.flags = cdli::can::kFlagFd | cdli::can::kFlagBrs | cdli::can::kFlagEsi;
  EXPECT_EQ(format_candump(l), "(12.500000) vcan0 007##3AB01");
}

TEST(Candump, RandomFramesRoundTripBothDirections) {
  std::mt19937 rng(1);
  const std::uint8_t fd_lens[] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};
  for (int i = 0; i < 2000; ++i) {
    LogLine l;
    l.timestamp_s = static_cast<double>(rng() % 100000U) + static_cast<double>(rng() % 1000000U) * 1e-6;
    l.iface = "can0";
    l.frame.id = rng() & 0x7FFU;
    const bool fd = (rng() & 1U) != 0U;
    const unsigned brs = ((rng() & 1U) != 0U) ? static_cast<unsigned>(cdli::can::kFlagBrs) : 0U;
    l.frame.flags = fd ? static_cast<std::uint8_t>(cdli::can::kFlagFd | brs) : static_cast<std::uint8_t>(0U);
    l.frame.len = fd ? fd_lens[rng() % 16U] : static_cast<std::uint8_t>(rng() % 9U);
    for (std::uint8_t k = 0; k < l.frame.len; ++k) l.frame.data[k] = static_cast<std::uint8_t>(rng());
    const std::string s = format_candump(l);
    LogLine back;
    std::string err;
    ASSERT_TRUE(parse_candump(s, back, err)) << s << ": " << err;
    EXPECT_EQ(format_candump(back), s);
    EXPECT_EQ(back.frame.id, l.frame.id);
    EXPECT_EQ(back.frame.flags, l.frame.flags);
    ASSERT_EQ(back.frame.len, l.frame.len);
    for (std::uint8_t k = 0; k < l.frame.len; ++k) EXPECT_EQ(back.frame.data[k], l.frame.data[k]);
  }
}

TEST(Candump, MalformedLinesAreRejectedWithAReason) {
  const char* bad[] = {
      "",
      "vcan0 123#00",                          // no timestamp
      "(1.0 vcan0 123#00",                     // unclosed
      "(x) vcan0 123#00",                      // bad timestamp
      "(1.0) vcan0 12#00",                     // 2-digit ID
      "(1.0) vcan0 12345678#00",               // extended ID
      "(1.0) vcan0 800#00",                    // above 0x7FF
      "(1.0) vcan0 123#0",                     // odd hex
      "(1.0) vcan0 123#GG",                    // bad hex
      "(1.0) vcan0 123#000102030405060708",    // 9-byte classic
      "(1.0) vcan0 123##1000102030405060708",  // 9-byte FD
      "(1.0) vcan0 123##",                     // FD without flags
      "(1.0) vcan0 123#R",                     // remote frame
      "(1.0) vcan0 123##9",                    // bad FD flags
  };
  for (const char* line : bad) {
    LogLine l;
    std::string err;
    EXPECT_FALSE(parse_candump(line, l, err)) << line;
    EXPECT_FALSE(err.empty()) << line;
  }
}

TEST(FrameDecoder, NamesFieldsWithUnitsAndVerifiesCrcOnceTheHeartbeatIsSeen) {
  using namespace cdli::protocol;
  FrameDecoder dec;
  ReelStatus s{};
  s.tension_N = 250.0F;
  s.length_m = 1.5;
  s.state = 4;
  Frame f;
  ASSERT_TRUE(encode(s, 2U, 0x1234U, f).ok());
  const std::string before = dec.describe(f);
  EXPECT_NE(before.find("crc unverified"), std::string::npos) << before;
  NodeHeartbeat hb{};
  hb.epoch = 0x1234;
  hb.fw_version = 0x00010000;
  Frame h;
  ASSERT_TRUE(encode(hb, 2U, 0U, h).ok());
  EXPECT_NE(dec.describe(h).find("NodeHeartbeat[2]"), std::string::npos);
  const std::string after = dec.describe(f);
  EXPECT_NE(after.find("ReelStatus[2] tension_N=250 N length_m=1.5 m"), std::string::npos) << after;
  EXPECT_EQ(after.find("unverified"), std::string::npos) << after;
  f.data[0] ^= 1U;
  EXPECT_NE(dec.describe(f).find("REJECTED: bad-crc"), std::string::npos);
  Frame unknown;
  unknown.id = 0x7FF;
  EXPECT_NE(dec.describe(unknown).find("unknown ID 0x7FF"), std::string::npos);
}
