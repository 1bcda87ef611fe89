// SPDX-License-Identifier: Apache-2.0
#include "cdli/protocol/crc.hpp"

namespace cdli::protocol {
namespace {

// 256-entry table built at compile time: one lookup per byte in the 5 kHz loop.
struct CrcTable {
  std::uint16_t v[256]{};
  constexpr CrcTable() {
    for (std::uint32_t i = 0U; i < 256U; ++i) {
      std::uint32_t c = i << 8U;
      for (std::uint32_t b = 0U; b < 8U; ++b) {
        c = ((c & 0x8000U) != 0U) ? ((c << 1U) ^ 0x1021U) : (c << 1U);
      }
      v[i] = static_cast<std::uint16_t>(c & 0xFFFFU);
    }
  }
};
constexpr CrcTable kTable{};

}  // namespace

std::uint16_t crc16_ccitt_false(const std::uint8_t* data, std::size_t len, std::uint16_t crc) {
  for (std::size_t i = 0U; i < len; ++i) {
    const std::uint32_t idx = ((static_cast<std::uint32_t>(crc) >> 8U) ^ data[i]) & 0xFFU;
    crc = static_cast<std::uint16_t>(((static_cast<std::uint32_t>(crc) << 8U) ^ kTable.v[idx]) & 0xFFFFU);
  }
  return crc;
}

}  // namespace cdli::protocol
