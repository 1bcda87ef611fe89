// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: any bytes as a received frame, through classification, every decoder, the
// E2E rules and the candump parser/decoder. Nothing may crash, hang or read out of bounds.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "candump.hpp"
#include "cdli/protocol/e2e.hpp"
#include "cdli/protocol/protocol.hpp"

using namespace cdli;
using namespace cdli::protocol;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 4U) {
    return 0;
  }
  can::Frame f;
  f.id = (static_cast<std::uint32_t>(data[0]) | (static_cast<std::uint32_t>(data[1]) << 8U)) & 0x7FFU;
  f.flags = static_cast<std::uint8_t>(data[2] & 0x07U);
  const std::size_t avail = size - 4U;
  f.len = static_cast<std::uint8_t>((data[3] <= can::kMaxFdLen) ? data[3] : can::kMaxFdLen);
  if (f.len > avail) {
    f.len = static_cast<std::uint8_t>(avail);
  }
  for (std::size_t i = 0U; i < f.len; ++i) {
    f.data[i] = data[4U + i];
  }
  const Classified c = classify(f.id);
  if (c.spec != nullptr) {
    double v[kMaxValues];
    const std::uint16_t epoch = static_cast<std::uint16_t>(data[0] << 8U | data[2]);
    // Flag 0x08: fix the CRC up, so the fuzzer also explores the field decoders behind it.
    if (((data[2] & 0x08U) != 0U) && (c.spec->e2e != E2e::kNone) && (f.len == c.spec->dlc)) {
      const std::uint16_t crc = e2e_crc(*c.spec, f, epoch);
      const std::size_t off = field_offset(*c.spec, find_role(*c.spec, FieldRole::kCrc));
      f.data[off] = static_cast<std::uint8_t>(crc & 0xFFU);
      f.data[off + 1U] = static_cast<std::uint8_t>(crc >> 8U);
    }
    const CodecResult r = decode_values(*c.spec, f, epoch, v, value_count(*c.spec));
    if (r.ok()) {
      // A frame that decodes must re-encode to the same field bytes (the CRC differs when the
      // padding, which encode zeroes, did not).
      can::Frame g;
      const std::size_t crc_off = field_offset(*c.spec, find_role(*c.spec, FieldRole::kCrc));
      if (!encode_values(*c.spec, c.node, v, value_count(*c.spec), epoch, g).ok()) {
        __builtin_trap();
      } else {
        for (std::size_t i = 0U; i < crc_off; ++i) {
          if (g.data[i] != f.data[i]) {
            __builtin_trap();
          }
        }
      }
    }
    (void)decode_values_unchecked(*c.spec, f, v, value_count(*c.spec));
    E2eStream s;
    (void)s.announce_epoch(epoch);
    (void)s.check(static_cast<std::uint8_t>(peek_raw(*c.spec, f, find_role(*c.spec, FieldRole::kSeq))));
  }
  static tools::FrameDecoder dec;
  (void)dec.describe(f);
  tools::LogLine l;
  std::string err;
  (void)tools::parse_candump(std::string_view(reinterpret_cast<const char*>(data), size), l, err);
  return 0;
}
