// SPDX-License-Identifier: Apache-2.0
#pragma once
// Versioned, CRC-checked parameters in two copies in non-volatile storage. A write goes to the
// older copy and is read back before it counts, so a power cut during a save leaves the other
// copy intact. Loading takes the newest valid copy; with none, the caller keeps its defaults
// and refuses to arm (the config fault).

#include <cstddef>
#include <cstdint>

#include "hal/hal.hpp"

namespace cdli::fw {

// CRC-32 (IEEE 802.3, reflected, poly 0xEDB88320, init and final XOR 0xFFFFFFFF); check value
// 0xCBF43926 over "123456789".
[[nodiscard]] std::uint32_t crc32(const std::uint8_t* data, std::size_t len);

enum class LoadResult : std::uint8_t {
  kLoadedCopyA,
  kLoadedCopyB,
  kNoValidCopy,      // both copies missing or corrupt: defaults stay
  kVersionMismatch,  // a valid copy of another layout version: defaults stay
  kStorageError,
};

class ParamStore {
 public:
  static constexpr std::uint32_t kMagic = 0x50524C43U;  // "CLRP"
  static constexpr std::size_t kHeaderSize = 16U;       // magic, version, size, sequence, crc

  ParamStore(hal::Storage& storage, std::uint16_t version) : storage_{storage}, version_{version} {}

  // Reads the newest valid copy into `data` (len bytes). On failure `data` is untouched.
  [[nodiscard]] LoadResult load(std::uint8_t* data, std::size_t len);
  // Writes `data` as the next copy and verifies it; false when the storage failed.
  [[nodiscard]] bool save(const std::uint8_t* data, std::size_t len);
  [[nodiscard]] std::uint32_t sequence() const { return sequence_; }

 private:
  [[nodiscard]] std::size_t copy_offset(std::uint8_t copy) const { return (copy == 0U) ? 0U : (storage_.size() / 2U); }
  // Validates the copy in place; fills seq on success. Reads in chunks: no buffer the size of
  // the block is needed.
  [[nodiscard]] bool valid_copy(std::uint8_t copy, std::size_t len, std::uint32_t& seq, bool& version_ok);

  hal::Storage& storage_;
  std::uint16_t version_;
  std::uint32_t sequence_{0U};
  std::uint8_t active_copy_{1U};  // so the first save goes to copy A
};

}  // namespace cdli::fw
