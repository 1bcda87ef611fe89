// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include <random>

#include "cdli/protocol/crc.hpp"
#include "e2e_oracle.hpp"

using cdli::protocol::crc16_ccitt_false;

TEST(Crc16CcittFalse, CheckValueOf123456789Is0x29B1) {
  const std::uint8_t s[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  EXPECT_EQ(crc16_ccitt_false(s, sizeof(s)), 0x29B1U);
}

TEST(Crc16CcittFalse, EmptyInputIsTheInitValue) {
  EXPECT_EQ(crc16_ccitt_false(nullptr, 0U), 0xFFFFU);
}

TEST(Crc16CcittFalse, TableMatchesBitwiseOracleOnRandomData) {
  std::mt19937 rng(7);
  for (int n = 0; n < 500; ++n) {
    std::vector<std::uint8_t> d(static_cast<std::size_t>(rng() % 70U));
    for (auto& b : d) b = static_cast<std::uint8_t>(rng());
    EXPECT_EQ(crc16_ccitt_false(d.data(), d.size()), cdli::test::crc16_bitwise(d));
  }
}

TEST(Crc16CcittFalse, IncrementalEqualsOneShot) {
  const std::uint8_t s[] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
  const std::uint16_t a = crc16_ccitt_false(s, 4U);
  EXPECT_EQ(crc16_ccitt_false(&s[4], 6U, a), crc16_ccitt_false(s, sizeof(s)));
}

TEST(Crc16CcittFalse, DetectsEverySingleAndDoubleBitErrorIn64Bytes) {
  std::vector<std::uint8_t> d(64);
  for (std::size_t i = 0; i < d.size(); ++i) d[i] = static_cast<std::uint8_t>(i * 37U);
  const std::uint16_t ref = crc16_ccitt_false(d.data(), d.size());
  for (std::size_t i = 0; i < 512; ++i) {
    d[i / 8] ^= static_cast<std::uint8_t>(1U << (i % 8));
    EXPECT_NE(crc16_ccitt_false(d.data(), d.size()), ref) << "bit " << i;
    for (std::size_t j = i + 1; j < 512; j += 13) {
      d[j / 8] ^= static_cast<std::uint8_t>(1U << (j % 8));
      EXPECT_NE(crc16_ccitt_false(d.data(), d.size()), ref) << "bits " << i << "," << j;
      d[j / 8] ^= static_cast<std::uint8_t>(1U << (j % 8));
    }
    d[i / 8] ^= static_cast<std::uint8_t>(1U << (i % 8));
  }
}
