// SPDX-License-Identifier: Apache-2.0
#pragma once
// A CAN / CAN FD frame with SocketCAN semantics, freestanding so the firmware can use it.

#include <cstddef>
#include <cstdint>

namespace cdli::can {

inline constexpr std::uint8_t kMaxClassicLen = 8U;
inline constexpr std::uint8_t kMaxFdLen = 64U;
inline constexpr std::uint32_t kMaxStdId = 0x7FFU;

enum FrameFlags : std::uint8_t {
  kFlagNone = 0U,
  kFlagFd = 1U << 0U,   // CAN FD format (FDF)
  kFlagBrs = 1U << 1U,  // bit-rate switch in the data phase
  kFlagEsi = 1U << 2U,  // error-state indicator of the transmitter
};

struct Frame {
  std::uint32_t id{0U};  // 11-bit standard identifier
  std::uint8_t len{0U};  // payload bytes: 0..8 classic, FD lengths up to 64
  std::uint8_t flags{kFlagNone};
  std::uint8_t data[kMaxFdLen]{};

  [[nodiscard]] constexpr bool is_fd() const { return (flags & kFlagFd) != 0U; }
  [[nodiscard]] constexpr bool brs() const { return (flags & kFlagBrs) != 0U; }
};

// The only payload lengths CAN FD can carry (DLC 0..15).
[[nodiscard]] constexpr bool is_valid_fd_len(std::uint8_t len) {
  return (len <= 8U) || (len == 12U) || (len == 16U) || (len == 20U) || (len == 24U) || (len == 32U) || (len == 48U) ||
         (len == 64U);
}

[[nodiscard]] constexpr bool is_valid_frame(const Frame& f) {
  if (f.id > kMaxStdId) {
    return false;
  }
  if (f.is_fd()) {
    return is_valid_fd_len(f.len);
  }
  return (f.len <= kMaxClassicLen) && ((f.flags & (kFlagBrs | kFlagEsi)) == 0U);
}

// DLC code (0..15) for a valid length; 0xFF for an invalid one.
[[nodiscard]] constexpr std::uint8_t len_to_dlc(std::uint8_t len) {
  if (len <= 8U) {
    return len;
  }
  switch (len) {
    case 12U:
      return 9U;
    case 16U:
      return 10U;
    case 20U:
      return 11U;
    case 24U:
      return 12U;
    case 32U:
      return 13U;
    case 48U:
      return 14U;
    case 64U:
      return 15U;
    default:
      return 0xFFU;
  }
}

[[nodiscard]] constexpr std::uint8_t dlc_to_len(std::uint8_t dlc) {
  constexpr std::uint8_t kLens[16] = {0U, 1U, 2U, 3U, 4U, 5U, 6U, 7U, 8U, 12U, 16U, 20U, 24U, 32U, 48U, 64U};
  return (dlc < 16U) ? kLens[dlc] : 0U;
}

}  // namespace cdli::can
