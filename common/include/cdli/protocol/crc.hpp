// SPDX-License-Identifier: Apache-2.0
#pragma once
// CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no final XOR; check value
// 0x29B1 over "123456789". The same polynomial AUTOSAR E2E profile 5 uses; Hamming distance 4
// for the payload sizes used here (<= 64 bytes), independent of the CAN FD frame CRC.

#include <cstddef>
#include <cstdint>

namespace cdli::protocol {

inline constexpr std::uint16_t kCrcInit = 0xFFFFU;

[[nodiscard]] std::uint16_t crc16_ccitt_false(const std::uint8_t* data, std::size_t len, std::uint16_t crc = kCrcInit);

}  // namespace cdli::protocol
