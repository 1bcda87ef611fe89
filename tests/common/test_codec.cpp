// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "cdli/protocol/protocol.hpp"
#include "e2e_oracle.hpp"

using namespace cdli::protocol;
using cdli::can::Frame;

namespace {

constexpr std::uint16_t kEpoch = 0xBEEF;

// Values in the middle of every field's range, flattened in field order.
std::vector<double> mid_values(const MessageSpec& m) {
  std::vector<double> v;
  for (std::size_t k = 0; k < m.n_fields; ++k) {
    const FieldSpec& f = m.fields[k];
    for (std::size_t e = 0; e < f.count; ++e) {
      double x = 0.5 * (f.min + f.max);
      if (f.wire != WireType::f32) x = std::round((x - f.offset) / f.scale) * f.scale + f.offset;
      v.push_back(x);
    }
  }
  return v;
}

std::size_t first_value_of(const MessageSpec& m, std::size_t k) {
  std::size_t vi = 0;
  for (std::size_t i = 0; i < k; ++i) vi += m.fields[i].count;
  return vi;
}

std::uint8_t sender_of(const MessageSpec& m, const std::vector<double>& v) {
  const std::size_t k = find_role(m, FieldRole::kSender);
  return (k == m.n_fields) ? 0U : static_cast<std::uint8_t>(v[first_value_of(m, k)]);
}

// Tolerance: half a resolution step for integer wire types, float rounding for f32.
double tol(const FieldSpec& f, double x) {
  return (f.wire == WireType::f32) ? std::abs(x) * 1e-7 : 0.5 * f.scale + 1e-12;
}

void expect_round_trip(const MessageSpec& m, const std::vector<double>& in, std::uint8_t node, const char* what) {
  Frame fr;
  const CodecResult er = encode_values(m, node, in.data(), in.size(), kEpoch, fr);
  ASSERT_TRUE(er.ok()) << m.name << " " << what << ": " << to_string(er.status) << " field " << m.fields[er.field].name;
  EXPECT_EQ(fr.id, m.id_base + node);
  EXPECT_EQ(fr.len, m.dlc);
  EXPECT_EQ(fr.is_fd(), m.fd);
  // The CRC is the documented one (independent oracle).
  const std::size_t crc_k = find_role(m, FieldRole::kCrc);
  const std::size_t crc_off = field_offset(m, crc_k);
  const std::uint16_t ep = (m.e2e == E2e::kImplicitEpoch) ? kEpoch : 0U;
  const auto wire_crc = static_cast<std::uint16_t>(fr.data[crc_off] | (fr.data[crc_off + 1] << 8U));
  EXPECT_EQ(wire_crc, cdli::test::e2e_crc(fr.id, sender_of(m, in), ep, fr.data, fr.len, crc_off)) << m.name;
  std::vector<double> out(in.size());
  const CodecResult dr = decode_values(m, fr, kEpoch, out.data(), out.size());
  ASSERT_TRUE(dr.ok()) << m.name << " " << what << ": " << to_string(dr.status);
  std::size_t vi = 0;
  for (std::size_t k = 0; k < m.n_fields; ++k) {
    for (std::size_t e = 0; e < m.fields[k].count; ++e, ++vi) {
      if (m.fields[k].role == FieldRole::kCrc) continue;
      EXPECT_NEAR(out[vi], in[vi], tol(m.fields[k], in[vi])) << m.name << "." << m.fields[k].name << " " << what;
    }
  }
}

}  // namespace

TEST(Codec, EveryMessageRoundTripsAtMidRange) {
  for (const auto& m : kMessages) expect_round_trip(m, mid_values(m), 0U, "mid");
}

TEST(Codec, EveryFieldRoundTripsAtItsMinimumAndMaximum) {
  for (const auto& m : kMessages) {
    for (std::size_t k = 0; k < m.n_fields; ++k) {
      if (m.fields[k].role == FieldRole::kCrc) continue;
      for (const bool at_max : {false, true}) {
        auto v = mid_values(m);
        const std::size_t vi = first_value_of(m, k);
        for (std::size_t e = 0; e < m.fields[k].count; ++e) v[vi + e] = at_max ? m.fields[k].max : m.fields[k].min;
        expect_round_trip(m, v, 0U, at_max ? "max" : "min");
      }
    }
  }
}

TEST(Codec, EveryNodeIdOfPerNodeMessagesRoundTrips) {
  for (const auto& m : kMessages) {
    for (std::uint8_t n = 0; n < m.id_count; ++n) expect_round_trip(m, mid_values(m), n, "node");
    auto v = mid_values(m);
    Frame fr;
    EXPECT_EQ(encode_values(m, m.id_count, v.data(), v.size(), kEpoch, fr).status, CodecStatus::kNodeOutOfRange);
  }
}

TEST(Codec, EncodeRefusesEveryFieldOutOfRangeAndNotFinite) {
  for (const auto& m : kMessages) {
    for (std::size_t k = 0; k < m.n_fields; ++k) {
      const FieldSpec& f = m.fields[k];
      if (f.role == FieldRole::kCrc) continue;  // the codec computes it
      const double step = (f.wire == WireType::f32) ? std::abs(f.max) : f.scale;
      for (const double bad : {f.min - step, f.max + step, std::numeric_limits<double>::quiet_NaN(),
                               std::numeric_limits<double>::infinity()}) {
        if (f.wire == WireType::f32 && std::isfinite(bad)) continue;  // +-3.4e38 is the whole f32 range
        auto v = mid_values(m);
        v[first_value_of(m, k) + f.count - 1U] = bad;
        Frame fr;
        const CodecResult r = encode_values(m, 0U, v.data(), v.size(), kEpoch, fr);
        EXPECT_EQ(r.status, CodecStatus::kOutOfRange) << m.name << "." << f.name << " = " << bad;
        EXPECT_EQ(r.field, k) << m.name << "." << f.name;
      }
    }
  }
}

TEST(Codec, DecodeRejectsARawValueBeyondTheFieldRange) {
  // GIVEN fields whose range is narrower than their wire type, a frame carrying raw max+1
  int checked = 0;
  for (const auto& m : kMessages) {
    for (std::size_t k = 0; k < m.n_fields; ++k) {
      const FieldSpec& f = m.fields[k];
      if (f.wire == WireType::f32 || f.role != FieldRole::kData) continue;
      const double rmax = std::floor((f.max - f.offset) / f.scale + 0.5);
      if (rmax + 1.0 > wire_max(f.wire)) continue;
      auto v = mid_values(m);
      Frame fr;
      ASSERT_TRUE(encode_values(m, 0U, v.data(), v.size(), kEpoch, fr).ok());
      const std::size_t off = field_offset(m, k);
      auto raw = static_cast<std::uint32_t>(static_cast<std::int64_t>(rmax + 1.0));
      for (std::size_t b = 0; b < wire_size(f.wire); ++b) fr.data[off + b] = static_cast<std::uint8_t>(raw >> (8U * b));
      const std::size_t crc_off = field_offset(m, find_role(m, FieldRole::kCrc));
      const std::uint16_t ep = (m.e2e == E2e::kImplicitEpoch) ? kEpoch : 0U;
      const std::uint16_t crc = cdli::test::e2e_crc(fr.id, sender_of(m, v), ep, fr.data, fr.len, crc_off);
      fr.data[crc_off] = static_cast<std::uint8_t>(crc);
      fr.data[crc_off + 1] = static_cast<std::uint8_t>(crc >> 8U);
      std::vector<double> out(v.size());
      const CodecResult r = decode_values(m, fr, kEpoch, out.data(), out.size());
      // THEN it is rejected, naming the field
      EXPECT_EQ(r.status, CodecStatus::kOutOfRange) << m.name << "." << f.name;
      EXPECT_EQ(r.field, k);
      ++checked;
    }
  }
  EXPECT_GT(checked, 10);
}

TEST(Codec, WrongDlcWrongFormatAndUnknownIdAreRejected) {
  const MessageSpec& m = spec(MsgId::ReelStatus);
  auto v = mid_values(m);
  Frame fr;
  ASSERT_TRUE(encode_values(m, 3U, v.data(), v.size(), kEpoch, fr).ok());
  std::vector<double> out(v.size());
  Frame shorter = fr;
  shorter.len = 12;
  EXPECT_EQ(decode_values(m, shorter, kEpoch, out.data(), out.size()).status, CodecStatus::kWrongLength);
  Frame classic = fr;
  classic.flags = 0;
  classic.len = 8;
  EXPECT_EQ(decode_values(m, classic, kEpoch, out.data(), out.size()).status, CodecStatus::kWrongFormat);
  EXPECT_EQ(classify(0x7FF).spec, nullptr);
  EXPECT_EQ(classify(0x0FF).spec, nullptr);
  ReelStatus rs{};
  std::uint8_t node = 0;
  EXPECT_EQ(decode(fr, kEpoch, rs, node).status, CodecStatus::kOk);
  EXPECT_EQ(node, 3U);
  HostHeartbeat hb{};
  EXPECT_EQ(decode(fr, kEpoch, hb, node).status, CodecStatus::kUnknownId);
}

TEST(Codec, EveryFlippedBitAndAWrongEpochGiveBadCrc) {
  for (const auto& m : kMessages) {
    auto v = mid_values(m);
    Frame fr;
    const auto node = static_cast<std::uint8_t>(m.id_count > 1U ? 1U : 0U);
    ASSERT_TRUE(encode_values(m, node, v.data(), v.size(), kEpoch, fr).ok()) << m.name;
    std::vector<double> out(v.size());
    for (std::size_t bit = 0; bit < 8U * fr.len; ++bit) {
      Frame bad = fr;
      bad.data[bit / 8] ^= static_cast<std::uint8_t>(1U << (bit % 8));
      EXPECT_EQ(decode_values(m, bad, kEpoch, out.data(), out.size()).status, CodecStatus::kBadCrc)
          << m.name << " bit " << bit;
    }
    if (m.e2e == E2e::kImplicitEpoch) {
      EXPECT_EQ(decode_values(m, fr, kEpoch ^ 1U, out.data(), out.size()).status, CodecStatus::kBadCrc) << m.name;
    }
  }
}

TEST(Codec, TypedReelStatusRoundTripsWithUnitsAndResolution) {
  ReelStatus s{};
  s.tension_N = 1234.56F;
  s.length_m = 3.141592;
  s.velocity_mps = -1.2345F;
  s.state = static_cast<std::uint8_t>(ReelState::kActive);
  s.faults = kFaultTensionLow | kFaultEncoder;
  s.setpoint_seq = 77;
  s.seq = 9;
  Frame f;
  ASSERT_TRUE(encode(s, 5U, kEpoch, f).ok());
  EXPECT_EQ(f.id, 0x105U);
  ReelStatus o{};
  std::uint8_t node = 0;
  ASSERT_TRUE(decode(f, kEpoch, o, node).ok());
  EXPECT_EQ(node, 5U);
  EXPECT_NEAR(o.tension_N, 1234.56F, 0.025F);
  EXPECT_NEAR(o.length_m, 3.141592, 0.5e-6);
  EXPECT_NEAR(o.velocity_mps, -1.2345F, 0.5e-4F);
  EXPECT_EQ(o.faults, kFaultTensionLow | kFaultEncoder);
  EXPECT_EQ(o.setpoint_seq, 77U);
  // The wire bytes are the documented layout: tension raw 24691 (0x6073) little-endian at byte 0.
  EXPECT_EQ(f.data[0], 0x73U);
  EXPECT_EQ(f.data[1], 0x60U);
}

TEST(Codec, RandomValuesRoundTrip) {
  std::mt19937 rng(42);
  for (int it = 0; it < 200; ++it) {
    for (const auto& m : kMessages) {
      std::vector<double> v;
      for (std::size_t k = 0; k < m.n_fields; ++k) {
        const FieldSpec& f = m.fields[k];
        for (std::size_t e = 0; e < f.count; ++e) {
          std::uniform_real_distribution<double> d(f.wire == WireType::f32 ? -1e6 : f.min,
                                                   f.wire == WireType::f32 ? 1e6 : f.max);
          double x = d(rng);
          if (f.wire != WireType::f32) {
            x = std::round((x - f.offset) / f.scale) * f.scale + f.offset;
            x = std::min(std::max(x, f.min), f.max);
          }
          v.push_back(x);
        }
      }
      expect_round_trip(m, v, 0U, "random");
    }
  }
}
