// SPDX-License-Identifier: Apache-2.0
#include "core/param_store.hpp"

namespace cdli::fw {

namespace {

struct Crc32Table {
  std::uint32_t v[256]{};
  constexpr Crc32Table() {
    for (std::uint32_t i = 0U; i < 256U; ++i) {
      std::uint32_t c = i;
      for (std::uint32_t b = 0U; b < 8U; ++b) {
        c = ((c & 1U) != 0U) ? (0xEDB88320U ^ (c >> 1U)) : (c >> 1U);
      }
      v[i] = c;
    }
  }
};
constexpr Crc32Table kCrc32{};

std::uint32_t crc32_update(std::uint32_t crc, const std::uint8_t* data, std::size_t len) {
  for (std::size_t i = 0U; i < len; ++i) {
    crc = kCrc32.v[(crc ^ data[i]) & 0xFFU] ^ (crc >> 8U);
  }
  return crc;
}

void put32(std::uint8_t* p, std::uint32_t v) {
  for (std::uint32_t b = 0U; b < 4U; ++b) {
    p[b] = static_cast<std::uint8_t>((v >> (8U * b)) & 0xFFU);
  }
}
std::uint32_t get32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8U) |
         (static_cast<std::uint32_t>(p[2]) << 16U) | (static_cast<std::uint32_t>(p[3]) << 24U);
}

}  // namespace

std::uint32_t crc32(const std::uint8_t* data, std::size_t len) {
  return crc32_update(0xFFFFFFFFU, data, len) ^ 0xFFFFFFFFU;
}

bool ParamStore::valid_copy(std::uint8_t copy, std::size_t len, std::uint32_t& seq, bool& version_ok) {
  version_ok = false;
  if ((kHeaderSize + len) > (storage_.size() / 2U)) {
    return false;
  }
  std::uint8_t h[kHeaderSize];
  const std::size_t base = copy_offset(copy);
  if (!storage_.read(base, h, sizeof(h))) {
    return false;
  }
  if ((get32(&h[0]) != kMagic) || (get32(&h[8]) != static_cast<std::uint32_t>(len))) {
    return false;
  }
  // CRC over the header's first 12 bytes and the payload.
  std::uint32_t crc = crc32_update(0xFFFFFFFFU, h, 12U);
  std::uint8_t chunk[32];
  std::size_t done = 0U;
  while (done < len) {
    const std::size_t n = ((len - done) < sizeof(chunk)) ? (len - done) : sizeof(chunk);
    if (!storage_.read(base + kHeaderSize + done, chunk, n)) {
      return false;
    }
    crc = crc32_update(crc, chunk, n);
    done += n;
  }
  if ((crc ^ 0xFFFFFFFFU) != get32(&h[12])) {
    return false;
  }
  version_ok = (static_cast<std::uint16_t>(get32(&h[4]) & 0xFFFFU) == version_);
  seq = get32(&h[4]) >> 16U;
  return true;
}

LoadResult ParamStore::load(std::uint8_t* data, std::size_t len) {
  std::uint32_t seq[2] = {0U, 0U};
  bool ver[2] = {false, false};
  const bool ok0 = valid_copy(0U, len, seq[0], ver[0]);
  const bool ok1 = valid_copy(1U, len, seq[1], ver[1]);
  const bool use0 = ok0 && ver[0];
  const bool use1 = ok1 && ver[1];
  if (!use0 && !use1) {
    return (ok0 || ok1) ? LoadResult::kVersionMismatch : LoadResult::kNoValidCopy;
  }
  std::uint8_t copy = use0 ? 0U : 1U;
  if (use0 && use1) {
    // Newest by 16-bit serial-number arithmetic, so the counter may wrap.
    const auto d = static_cast<std::uint16_t>(seq[1] - seq[0]);
    copy = ((d != 0U) && (d < 0x8000U)) ? 1U : 0U;
  }
  if (!storage_.read(copy_offset(copy) + kHeaderSize, data, len)) {
    return LoadResult::kStorageError;
  }
  active_copy_ = copy;
  sequence_ = seq[copy];
  return (copy == 0U) ? LoadResult::kLoadedCopyA : LoadResult::kLoadedCopyB;
}

bool ParamStore::save(const std::uint8_t* data, std::size_t len) {
  if ((kHeaderSize + len) > (storage_.size() / 2U)) {
    return false;
  }
  const auto target = static_cast<std::uint8_t>(1U - active_copy_);
  const std::uint32_t next_seq = (sequence_ + 1U) & 0xFFFFU;
  std::uint8_t h[kHeaderSize];
  put32(&h[0], kMagic);
  put32(&h[4], static_cast<std::uint32_t>(version_) | (next_seq << 16U));
  put32(&h[8], static_cast<std::uint32_t>(len));
  std::uint32_t crc = crc32_update(0xFFFFFFFFU, h, 12U);
  crc = crc32_update(crc, data, len) ^ 0xFFFFFFFFU;
  put32(&h[12], crc);
  const std::size_t base = copy_offset(target);
  // Payload first, header last: a cut mid-write leaves this copy invalid, the other intact.
  if (!storage_.write(base + kHeaderSize, data, len) || !storage_.write(base, h, sizeof(h))) {
    return false;
  }
  std::uint32_t seq = 0U;
  bool ver = false;
  if (!valid_copy(target, len, seq, ver) || !ver || (seq != next_seq)) {
    return false;
  }
  active_copy_ = target;
  sequence_ = next_seq;
  return true;
}

}  // namespace cdli::fw
