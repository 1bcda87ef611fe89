// SPDX-License-Identifier: Apache-2.0
#pragma once
// An independent restatement of the E2E CRC rule of docs/protocol.md (bitwise CRC, no table),
// so tests do not check the codec with its own code.

#include <cstddef>
#include <cstdint>
#include <vector>

namespace cdli::test {

inline std::uint16_t crc16_bitwise(const std::vector<std::uint8_t>& bytes) {
  std::uint16_t crc = 0xFFFFU;
  for (std::uint8_t b : bytes) {
    crc = static_cast<std::uint16_t>(crc ^ (static_cast<std::uint16_t>(b) << 8U));
    for (int i = 0; i < 8; ++i) {
      crc = ((crc & 0x8000U) != 0U) ? static_cast<std::uint16_t>((crc << 1U) ^ 0x1021U)
                                    : static_cast<std::uint16_t>(crc << 1U);
    }
  }
  return crc;
}

// CRC of a frame per the documented rule: data ID (CAN ID | sender << 11), epoch, payload without
// the two CRC bytes at crc_off.
inline std::uint16_t e2e_crc(std::uint32_t can_id, std::uint8_t sender, std::uint16_t epoch, const std::uint8_t* data,
                             std::size_t len, std::size_t crc_off) {
  const auto did = static_cast<std::uint16_t>(can_id | (static_cast<std::uint32_t>(sender) << 11U));
  std::vector<std::uint8_t> b = {static_cast<std::uint8_t>(did & 0xFFU), static_cast<std::uint8_t>(did >> 8U),
                                 static_cast<std::uint8_t>(epoch & 0xFFU), static_cast<std::uint8_t>(epoch >> 8U)};
  for (std::size_t i = 0; i < len; ++i) {
    if (i != crc_off && i != crc_off + 1U) {
      b.push_back(data[i]);
    }
  }
  return crc16_bitwise(b);
}

}  // namespace cdli::test
