// SPDX-License-Identifier: Apache-2.0
#include <cmath>
#include <cstring>

#include "cdli/protocol/crc.hpp"
#include "cdli/protocol/protocol.hpp"

namespace cdli::protocol {
namespace {

void put_le(std::uint8_t* p, std::uint32_t raw, std::uint8_t size) {
  for (std::uint8_t b = 0U; b < size; ++b) {
    p[b] = static_cast<std::uint8_t>((raw >> (8U * b)) & 0xFFU);
  }
}

[[nodiscard]] std::uint32_t get_le(const std::uint8_t* p, std::uint8_t size) {
  std::uint32_t raw = 0U;
  for (std::uint8_t b = 0U; b < size; ++b) {
    raw |= static_cast<std::uint32_t>(p[b]) << (8U * b);
  }
  return raw;
}

// Raw bits as the wire type's integer value (f32 fields are handled apart).
[[nodiscard]] std::int64_t raw_to_int(WireType w, std::uint32_t raw) {
  switch (w) {
    case WireType::i8:
      return static_cast<std::int8_t>(static_cast<std::uint8_t>(raw & 0xFFU));
    case WireType::i16:
      return static_cast<std::int16_t>(static_cast<std::uint16_t>(raw & 0xFFFFU));
    case WireType::i32:
      return static_cast<std::int32_t>(raw);
    default:
      return static_cast<std::int64_t>(raw);
  }
}

[[nodiscard]] bool is_unscaled(const FieldSpec& f) {
  return (f.scale == 1.0) && (f.offset == 0.0);
}

// Physical value to raw bits; false when not finite or outside [min, max] after rounding. Only
// a subtraction, a multiplication and a comparison in double, no division or floor.
[[nodiscard]] bool to_raw(const FieldSpec& f, double phys, std::uint32_t& raw) {
  if (!std::isfinite(phys)) {
    return false;
  }
  if (f.wire == WireType::f32) {
    if ((phys < f.min) || (phys > f.max)) {
      return false;
    }
    const auto x = static_cast<float>(phys);
    std::memcpy(&raw, &x, sizeof(raw));
    return true;
  }
  const double q = is_unscaled(f) ? phys : ((phys - f.offset) * f.inv_scale);
  // Reject before converting, so the conversion never overflows.
  if ((q < (static_cast<double>(f.raw_min) - 0.5)) || (q >= (static_cast<double>(f.raw_max) + 0.5))) {
    return false;
  }
  const std::int64_t r = cx_round(q);
  if ((r < f.raw_min) || (r > f.raw_max)) {
    return false;
  }
  raw = static_cast<std::uint32_t>(r & 0xFFFFFFFFLL);
  return true;
}

[[nodiscard]] bool from_raw(const FieldSpec& f, std::uint32_t raw, double& phys) {
  if (f.wire == WireType::f32) {
    float x = 0.0F;
    std::memcpy(&x, &raw, sizeof(x));
    phys = static_cast<double>(x);
    return std::isfinite(phys) && (phys >= f.min) && (phys <= f.max);
  }
  const std::int64_t n = raw_to_int(f.wire, raw);
  phys = is_unscaled(f) ? static_cast<double>(n) : ((static_cast<double>(n) * f.scale) + f.offset);
  return (n >= f.raw_min) && (n <= f.raw_max);
}

// CRC over data ID and epoch (little-endian), then the payload up to the CRC field; the
// padding after it is covered too, so a frame differs in no byte the CRC does not see.
[[nodiscard]] std::uint16_t frame_crc(const MessageSpec& m, const can::Frame& f, std::uint16_t epoch) {
  const std::size_t crc_idx = find_role(m, FieldRole::kCrc);
  const std::size_t crc_off = field_offset(m, crc_idx);
  const std::uint8_t sender = peek_sender(m, f);
  const std::uint16_t did = data_id(f.id, sender);
  const std::uint16_t ep = (m.e2e == E2e::kImplicitEpoch) ? epoch : static_cast<std::uint16_t>(0U);
  const std::uint8_t head[4] = {static_cast<std::uint8_t>(did & 0xFFU), static_cast<std::uint8_t>(did >> 8U),
                                static_cast<std::uint8_t>(ep & 0xFFU), static_cast<std::uint8_t>(ep >> 8U)};
  std::uint16_t crc = crc16_ccitt_false(head, sizeof(head));
  crc = crc16_ccitt_false(f.data, crc_off, crc);
  const std::size_t after = crc_off + 2U;
  if (after < m.dlc) {
    crc = crc16_ccitt_false(&f.data[after], m.dlc - after, crc);
  }
  return crc;
}

}  // namespace

std::uint8_t peek_sender(const MessageSpec& m, const can::Frame& in) {
  const std::size_t k = find_role(m, FieldRole::kSender);
  if (k == m.n_fields) {
    return 0U;
  }
  return static_cast<std::uint8_t>(peek_raw(m, in, k));
}

std::uint32_t peek_raw(const MessageSpec& m, const can::Frame& in, std::size_t k) {
  if (k >= m.n_fields) {
    return 0U;
  }
  const std::size_t off = field_offset(m, k);
  const std::uint8_t size = wire_size(m.fields[k].wire);
  if ((off + size) > in.len) {
    return 0U;
  }
  return get_le(&in.data[off], size);
}

CodecResult encode_values(const MessageSpec& m, std::uint8_t node, const double* values, std::size_t n,
                          std::uint16_t epoch, can::Frame& out) {
  if (n != value_count(m)) {
    return CodecResult{CodecStatus::kBadValueCount, 0U};
  }
  if (node >= m.id_count) {
    return CodecResult{CodecStatus::kNodeOutOfRange, 0U};
  }
  out = can::Frame{};
  out.id = static_cast<std::uint32_t>(m.id_base) + node;
  out.len = m.dlc;
  out.flags =
      m.fd ? static_cast<std::uint8_t>(can::kFlagFd | can::kFlagBrs) : static_cast<std::uint8_t>(can::kFlagNone);
  std::size_t off = 0U;
  std::size_t vi = 0U;
  for (std::size_t k = 0U; k < m.n_fields; ++k) {
    const FieldSpec& f = m.fields[k];
    const std::uint8_t size = wire_size(f.wire);
    for (std::size_t e = 0U; e < f.count; ++e) {
      std::uint32_t raw = 0U;
      if (f.role != FieldRole::kCrc) {
        if (!to_raw(f, values[vi], raw)) {
          return CodecResult{CodecStatus::kOutOfRange, static_cast<std::uint8_t>(k)};
        }
      }
      put_le(&out.data[off], raw, size);
      off += size;
      ++vi;
    }
  }
  if (m.e2e != E2e::kNone) {
    const std::size_t crc_off = field_offset(m, find_role(m, FieldRole::kCrc));
    put_le(&out.data[crc_off], frame_crc(m, out, epoch), 2U);
  }
  return CodecResult{};
}

namespace {
CodecResult decode_impl(const MessageSpec& m, const can::Frame& in, std::uint16_t epoch, double* values, std::size_t n,
                        bool check_crc) {
  if (n != value_count(m)) {
    return CodecResult{CodecStatus::kBadValueCount, 0U};
  }
  if ((in.id < m.id_base) || (in.id >= (static_cast<std::uint32_t>(m.id_base) + m.id_count))) {
    return CodecResult{CodecStatus::kUnknownId, 0U};
  }
  if (in.is_fd() != m.fd) {
    return CodecResult{CodecStatus::kWrongFormat, 0U};
  }
  if (in.len != m.dlc) {
    return CodecResult{CodecStatus::kWrongLength, 0U};
  }
  if (check_crc && (m.e2e != E2e::kNone)) {
    const std::size_t crc_off = field_offset(m, find_role(m, FieldRole::kCrc));
    if (static_cast<std::uint16_t>(get_le(&in.data[crc_off], 2U)) != frame_crc(m, in, epoch)) {
      return CodecResult{CodecStatus::kBadCrc, static_cast<std::uint8_t>(m.n_fields - 1U)};
    }
  }
  std::size_t off = 0U;
  std::size_t vi = 0U;
  for (std::size_t k = 0U; k < m.n_fields; ++k) {
    const FieldSpec& f = m.fields[k];
    const std::uint8_t size = wire_size(f.wire);
    for (std::size_t e = 0U; e < f.count; ++e) {
      if (!from_raw(f, get_le(&in.data[off], size), values[vi])) {
        return CodecResult{CodecStatus::kOutOfRange, static_cast<std::uint8_t>(k)};
      }
      off += size;
      ++vi;
    }
  }
  return CodecResult{};
}

}  // namespace

CodecResult decode_values(const MessageSpec& m, const can::Frame& in, std::uint16_t epoch, double* values,
                          std::size_t n) {
  return decode_impl(m, in, epoch, values, n, true);
}

std::uint16_t e2e_crc(const MessageSpec& m, const can::Frame& f, std::uint16_t epoch) {
  return frame_crc(m, f, epoch);
}

CodecResult decode_values_unchecked(const MessageSpec& m, const can::Frame& in, double* values, std::size_t n) {
  return decode_impl(m, in, 0U, values, n, false);
}

}  // namespace cdli::protocol
