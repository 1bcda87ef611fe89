// SPDX-License-Identifier: Apache-2.0
#pragma once
// The CAN FD message set as data (specs) and as types (one struct per message), both expanded
// from messages.def.hpp, plus a table-driven codec. Freestanding: no heap, no exceptions.

#include <array>
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "cdli/can/frame.hpp"
#include "cdli/protocol/messages.def.hpp"

namespace cdli::protocol {

enum class WireType : std::uint8_t { u8, i8, u16, i16, u32, i32, f32 };

[[nodiscard]] constexpr std::uint8_t wire_size(WireType w) {
  switch (w) {
    case WireType::u8:
    case WireType::i8:
      return 1U;
    case WireType::u16:
    case WireType::i16:
      return 2U;
    case WireType::u32:
    case WireType::i32:
    case WireType::f32:
      return 4U;
  }
  return 0U;
}

[[nodiscard]] constexpr bool wire_signed(WireType w) {
  return (w == WireType::i8) || (w == WireType::i16) || (w == WireType::i32) || (w == WireType::f32);
}

[[nodiscard]] constexpr const char* to_string(WireType w) {
  switch (w) {
    case WireType::u8:
      return "u8";
    case WireType::i8:
      return "i8";
    case WireType::u16:
      return "u16";
    case WireType::i16:
      return "i16";
    case WireType::u32:
      return "u32";
    case WireType::i32:
      return "i32";
    case WireType::f32:
      return "f32";
  }
  return "?";
}

// Raw integer range of a wire type, as doubles (exact for all of them).
[[nodiscard]] constexpr double wire_min(WireType w) {
  switch (w) {
    case WireType::i8:
      return -128.0;
    case WireType::i16:
      return -32768.0;
    case WireType::i32:
      return -2147483648.0;
    case WireType::f32:
      return -3.4028234663852886e38;
    default:
      return 0.0;
  }
}
[[nodiscard]] constexpr double wire_max(WireType w) {
  switch (w) {
    case WireType::u8:
      return 255.0;
    case WireType::i8:
      return 127.0;
    case WireType::u16:
      return 65535.0;
    case WireType::i16:
      return 32767.0;
    case WireType::u32:
      return 4294967295.0;
    case WireType::i32:
      return 2147483647.0;
    case WireType::f32:
      return 3.4028234663852886e38;
  }
  return 0.0;
}

// kSeq, kCrc, kEpoch and kSender are the end-to-end protection fields (see e2e.hpp).
enum class FieldRole : std::uint8_t { kData, kSeq, kCrc, kEpoch, kSender };
enum class E2e : std::uint8_t { kNone, kImplicitEpoch, kExplicitEpoch };
enum class RatePer : std::uint8_t { kPerBus, kPerReel, kPerFtNode, kPerImuNode, kPerHost };

struct FieldSpec {
  const char* name;
  WireType wire;
  std::uint8_t count;  // array elements, each `wire` wide
  double scale;
  double offset;
  const char* unit;
  double min;
  double max;
  FieldRole role;
  const char* doc;
  // Derived at compile time, so the codec needs no division or floor at run time (the M4 does
  // double precision in software): the raw range and the reciprocal of the scale.
  std::int64_t raw_min;
  std::int64_t raw_max;
  double inv_scale;
};

// round(x), half away from zero, usable in constant expressions (|x| < 2^62).
[[nodiscard]] constexpr std::int64_t cx_round(double x) {
  // Truncate, then look at the exact remainder (x - i is exact for |x| < 2^52): no x + 0.5 step,
  // which rounds 0.49999999999999994 up.
  const auto i = static_cast<std::int64_t>(x);
  const double frac = x - static_cast<double>(i);
  if (frac >= 0.5) {
    return i + 1;
  }
  if (frac <= -0.5) {
    return i - 1;
  }
  return i;
}
[[nodiscard]] constexpr std::int64_t raw_of(double phys, double scale, double offset) {
  return cx_round((phys - offset) / scale);
}

struct MessageSpec {
  const char* name;
  std::uint16_t id_base;
  std::uint8_t id_count;
  std::uint8_t dlc;
  bool fd;
  E2e e2e;
  double rate_hz;
  RatePer rate_per;
  const char* doc;
  const FieldSpec* fields;
  std::uint8_t n_fields;
};

// ---- specs, expanded from the table ----

#define CDLI_GEN_FIELD_SPEC(name, wire, ctype, count, scale, offset, unit, mn, mx, role, doc) \
  FieldSpec{#name,                                                                            \
            WireType::wire,                                                                   \
            count,                                                                            \
            scale,                                                                            \
            offset,                                                                           \
            unit,                                                                             \
            mn,                                                                               \
            mx,                                                                               \
            FieldRole::role,                                                                  \
            doc,                                                                              \
            (WireType::wire == WireType::f32) ? 0 : raw_of(mn, scale, offset),                \
            (WireType::wire == WireType::f32) ? 0 : raw_of(mx, scale, offset),                \
            1.0 / (scale)},
#define CDLI_GEN_FIELD_ARRAY(Name, id_base, id_count, dlc, fd, e2e, rate_hz, rate_per, doc) \
  inline constexpr FieldSpec kFields_##Name[] = {CDLI_FIELDS_##Name(CDLI_GEN_FIELD_SPEC)};
CDLI_MESSAGES(CDLI_GEN_FIELD_ARRAY)
#undef CDLI_GEN_FIELD_ARRAY
#undef CDLI_GEN_FIELD_SPEC

#define CDLI_GEN_ENUM(Name, ...) Name,
enum class MsgId : std::uint8_t { CDLI_MESSAGES(CDLI_GEN_ENUM) kCount };
#undef CDLI_GEN_ENUM

inline constexpr std::size_t kMessageCount = static_cast<std::size_t>(MsgId::kCount);

#define CDLI_GEN_MSG_SPEC(Name, id_base, id_count, dlc, fd, e2e, rate_hz, rate_per, doc) \
  MessageSpec{#Name,                                                                     \
              id_base,                                                                   \
              id_count,                                                                  \
              dlc,                                                                       \
              fd,                                                                        \
              E2e::e2e,                                                                  \
              rate_hz,                                                                   \
              RatePer::rate_per,                                                         \
              doc,                                                                       \
              kFields_##Name,                                                            \
              static_cast<std::uint8_t>(sizeof(kFields_##Name) / sizeof(kFields_##Name[0]))},
inline constexpr MessageSpec kMessages[kMessageCount] = {CDLI_MESSAGES(CDLI_GEN_MSG_SPEC)};
#undef CDLI_GEN_MSG_SPEC

[[nodiscard]] constexpr const MessageSpec& spec(MsgId id) {
  return kMessages[static_cast<std::size_t>(id)];
}

// Byte offset of field i inside the payload.
[[nodiscard]] constexpr std::size_t field_offset(const MessageSpec& m, std::size_t i) {
  std::size_t off = 0U;
  for (std::size_t k = 0U; (k < i) && (k < m.n_fields); ++k) {
    off += static_cast<std::size_t>(wire_size(m.fields[k].wire)) * m.fields[k].count;
  }
  return off;
}
[[nodiscard]] constexpr std::size_t payload_used(const MessageSpec& m) {
  return field_offset(m, m.n_fields);
}

// Number of scalar values (array fields count each element).
[[nodiscard]] constexpr std::size_t value_count(const MessageSpec& m) {
  std::size_t n = 0U;
  for (std::size_t k = 0U; k < m.n_fields; ++k) {
    n += m.fields[k].count;
  }
  return n;
}
inline constexpr std::size_t kMaxValues = 32U;

// Index of the first field with a role, or n_fields when absent.
[[nodiscard]] constexpr std::size_t find_role(const MessageSpec& m, FieldRole r) {
  for (std::size_t k = 0U; k < m.n_fields; ++k) {
    if (m.fields[k].role == r) {
      return k;
    }
  }
  return m.n_fields;
}

// ---- compile-time consistency of the table ----

[[nodiscard]] constexpr bool table_is_consistent() {
  for (std::size_t i = 0U; i < kMessageCount; ++i) {
    const MessageSpec& m = kMessages[i];
    if ((payload_used(m) > m.dlc) || (value_count(m) > kMaxValues)) {
      return false;
    }
    if (m.fd ? !can::is_valid_fd_len(m.dlc) : (m.dlc > can::kMaxClassicLen)) {
      return false;
    }
    if ((static_cast<std::uint32_t>(m.id_base) + m.id_count - 1U) > can::kMaxStdId) {
      return false;
    }
    // E2E messages: exactly one seq and one crc, the crc last; explicit-epoch ones carry it.
    if (m.e2e != E2e::kNone) {
      if ((find_role(m, FieldRole::kSeq) == m.n_fields) || (find_role(m, FieldRole::kCrc) != (m.n_fields - 1U))) {
        return false;
      }
      if ((m.e2e == E2e::kExplicitEpoch) != (find_role(m, FieldRole::kEpoch) != m.n_fields)) {
        return false;
      }
    }
    for (std::size_t k = 0U; k < m.n_fields; ++k) {
      const FieldSpec& f = m.fields[k];
      if ((f.count == 0U) || !(f.scale > 0.0) || (f.min > f.max)) {
        return false;
      }
      if (f.wire != WireType::f32) {
        const double rmin = (f.min - f.offset) / f.scale;
        const double rmax = (f.max - f.offset) / f.scale;
        if ((rmin < wire_min(f.wire) - 0.5) || (rmax > wire_max(f.wire) + 0.5)) {
          return false;  // the physical range does not fit the wire type
        }
      }
    }
    // No two messages share an ID.
    for (std::size_t j = i + 1U; j < kMessageCount; ++j) {
      const MessageSpec& o = kMessages[j];
      const bool disjoint = (static_cast<std::uint32_t>(m.id_base) + m.id_count <= o.id_base) ||
                            (static_cast<std::uint32_t>(o.id_base) + o.id_count <= m.id_base);
      if (!disjoint) {
        return false;
      }
    }
  }
  return true;
}
static_assert(table_is_consistent(), "messages.def.hpp: layout, range, E2E or ID overlap error");

// ---- the codec ----

enum class CodecStatus : std::uint8_t {
  kOk = 0U,
  kUnknownId,
  kWrongFormat,  // classic vs FD does not match the table
  kWrongLength,  // DLC differs from the table
  kNodeOutOfRange,
  kOutOfRange,  // a field value outside its physical range (or not finite)
  kBadCrc,      // corrupted, wrong data ID, or protected with another epoch
  kBadValueCount,
};

[[nodiscard]] constexpr const char* to_string(CodecStatus s) {
  switch (s) {
    case CodecStatus::kOk:
      return "ok";
    case CodecStatus::kUnknownId:
      return "unknown-id";
    case CodecStatus::kWrongFormat:
      return "wrong-format";
    case CodecStatus::kWrongLength:
      return "wrong-dlc";
    case CodecStatus::kNodeOutOfRange:
      return "node-out-of-range";
    case CodecStatus::kOutOfRange:
      return "out-of-range";
    case CodecStatus::kBadCrc:
      return "bad-crc";
    case CodecStatus::kBadValueCount:
      return "bad-value-count";
  }
  return "unknown";
}

struct CodecResult {
  CodecStatus status{CodecStatus::kOk};
  std::uint8_t field{0U};  // offending field index for kOutOfRange
  [[nodiscard]] constexpr bool ok() const { return status == CodecStatus::kOk; }
};

struct Classified {
  const MessageSpec* spec{nullptr};  // null for an unknown ID
  MsgId id{MsgId::kCount};
  std::uint8_t node{0U};
};

[[nodiscard]] constexpr Classified classify(std::uint32_t can_id) {
  for (std::size_t i = 0U; i < kMessageCount; ++i) {
    const MessageSpec& m = kMessages[i];
    if ((can_id >= m.id_base) && (can_id < (static_cast<std::uint32_t>(m.id_base) + m.id_count))) {
      return Classified{&m, static_cast<MsgId>(i), static_cast<std::uint8_t>(can_id - m.id_base)};
    }
  }
  return Classified{};
}

// The E2E data ID: the CAN ID in the low 11 bits, the sender slot above it, so that each
// (message, node, sender) stream is protected under its own ID.
[[nodiscard]] constexpr std::uint16_t data_id(std::uint32_t can_id, std::uint8_t sender) {
  return static_cast<std::uint16_t>((can_id & can::kMaxStdId) | (static_cast<std::uint32_t>(sender & 0x1FU) << 11U));
}

// Encode `n` scalar values (in field order, arrays flattened) into a frame for `node`.
// seq comes from the values; crc is computed (its value is ignored). `epoch` is the sender's
// epoch for kImplicitEpoch messages and ignored otherwise.
[[nodiscard]] CodecResult encode_values(const MessageSpec& m, std::uint8_t node, const double* values, std::size_t n,
                                        std::uint16_t epoch, can::Frame& out);
// Decode a frame already classified as `m`: checks format, DLC, CRC, then every range.
[[nodiscard]] CodecResult decode_values(const MessageSpec& m, const can::Frame& in, std::uint16_t epoch, double* values,
                                        std::size_t n);
// The same without the CRC check: for diagnostics tools that have not seen the epoch yet.
[[nodiscard]] CodecResult decode_values_unchecked(const MessageSpec& m, const can::Frame& in, double* values,
                                                  std::size_t n);
// The E2E CRC a frame of `m` must carry (see docs/protocol.md); for tools and fuzzing.
[[nodiscard]] std::uint16_t e2e_crc(const MessageSpec& m, const can::Frame& f, std::uint16_t epoch);
// The raw sender slot of a frame (0 when the message has none), read before decoding so a
// receiver can pick that sender's epoch.
[[nodiscard]] std::uint8_t peek_sender(const MessageSpec& m, const can::Frame& in);
// The raw value of the first element of field `k` (for seq/epoch before a full decode).
[[nodiscard]] std::uint32_t peek_raw(const MessageSpec& m, const can::Frame& in, std::size_t k);

// ---- typed messages ----

template <typename T, std::size_t N>
using Member = std::conditional_t<N == 1U, T, std::array<T, N>>;

#define CDLI_GEN_MEMBER(name, wire, ctype, count, ...) Member<ctype, count> name{};
#define CDLI_GEN_STRUCT(Name, ...)            \
  struct Name {                               \
    static constexpr MsgId kId = MsgId::Name; \
    CDLI_FIELDS_##Name(CDLI_GEN_MEMBER)       \
  };
CDLI_MESSAGES(CDLI_GEN_STRUCT)
#undef CDLI_GEN_STRUCT
#undef CDLI_GEN_MEMBER

namespace detail {
template <typename T>
constexpr void put(double*& v, const T& x) {
  if constexpr (std::is_arithmetic_v<T>) {
    *v = static_cast<double>(x);
    ++v;
  } else {
    for (const auto& e : x) {
      *v = static_cast<double>(e);
      ++v;
    }
  }
}
template <typename T>
constexpr void get(const double*& v, T& x) {
  if constexpr (std::is_arithmetic_v<T>) {
    x = static_cast<T>(*v);
    ++v;
  } else {
    for (auto& e : x) {
      e = static_cast<typename T::value_type>(*v);
      ++v;
    }
  }
}
}  // namespace detail

#define CDLI_GEN_PUT(name, ...) detail::put(v, msg.name);
#define CDLI_GEN_GET(name, ...) detail::get(v, msg.name);
#define CDLI_GEN_CONV(Name, ...)                        \
  inline void to_values(const Name& msg, double* v) {   \
    CDLI_FIELDS_##Name(CDLI_GEN_PUT)                    \
  }                                                     \
  inline void from_values(const double* v, Name& msg) { \
    CDLI_FIELDS_##Name(CDLI_GEN_GET)                    \
  }
CDLI_MESSAGES(CDLI_GEN_CONV)
#undef CDLI_GEN_CONV
#undef CDLI_GEN_GET
#undef CDLI_GEN_PUT

// Typed encode: `node` selects the ID for per-node messages (0 for broadcast ones).
template <typename T>
[[nodiscard]] CodecResult encode(const T& msg, std::uint8_t node, std::uint16_t epoch, can::Frame& out) {
  double v[kMaxValues]{};
  to_values(msg, v);
  const MessageSpec& m = spec(T::kId);
  return encode_values(m, node, v, value_count(m), epoch, out);
}

// Typed decode: the frame's ID must belong to T; `node` receives the node index.
template <typename T>
[[nodiscard]] CodecResult decode(const can::Frame& in, std::uint16_t epoch, T& msg, std::uint8_t& node) {
  const Classified c = classify(in.id);
  if (c.id != T::kId) {
    return CodecResult{CodecStatus::kUnknownId, 0U};
  }
  double v[kMaxValues]{};
  const CodecResult r = decode_values(*c.spec, in, epoch, v, value_count(*c.spec));
  if (r.ok()) {
    from_values(v, msg);
    node = c.node;
  }
  return r;
}

// ---- enumerations the fields refer to ----

// Reel states (the reel-firmware issue): TIMEOUT, FAULT and ESTOP are latched.
enum class ReelState : std::uint8_t { kBoot = 0U, kSelfTest, kIdle, kPretension, kActive, kTimeout, kFault, kEStop };
enum class SetpointMode : std::uint8_t { kDisabled = 0U, kTrack, kHoldMinimum, kControlledStop };
enum class Command : std::uint8_t { kClearFaults = 1U, kArm, kDisarm, kSetLengthOffset, kReboot, kSelfTest };
enum class Sender : std::uint8_t { kBridge = 0U, kDashboard, kCli, kOther };
enum class ParamOp : std::uint8_t { kGet = 1U, kSet, kSave };
enum class ParamResult : std::uint8_t {
  kOk = 0U,
  kUnknownId,
  kOutOfRange,
  kReadOnly,
  kStorageError,
  kRefusedWhileArmed
};

// Active fault bits of ReelStatus.faults; the first one to latch and its detail code travel in
// ReelTelemetry.first_fault / fault_reason.
enum FaultBit : std::uint16_t {
  kFaultTensionLow = 1U << 0U,     // below tau_min (slack)
  kFaultTensionHigh = 1U << 1U,    // above tau_max
  kFaultTensionSensor = 1U << 2U,  // out of range, at a rail, stuck, or not a number
  kFaultOverCurrent = 1U << 3U,
  kFaultLengthRange = 1U << 4U,     // cable length outside its configured range
  kFaultCableCut = 1U << 5U,        // tension collapse under command, or drum over-speed
  kFaultTensionCurrent = 1U << 6U,  // tension inconsistent with the motor current
  kFaultOverTemperature = 1U << 7U,
  kFaultBusVoltage = 1U << 8U,
  kFaultDriver = 1U << 9U,  // the driver's fault pin
  kFaultEncoder = 1U << 10U,
  kFaultSetpointTimeout = 1U << 11U,  // no valid new setpoint within the timeout
  kFaultLoopTiming = 1U << 12U,       // a run of control periods outside the window, or overruns
  kFaultEStop = 1U << 13U,            // hardwired input or the CAN broadcast
  kFaultSelfTest = 1U << 14U,
  kFaultConfig = 1U << 15U,  // parameter CRC or version mismatch: defaults loaded
};

// Bit i's name, for tools and docs.
inline constexpr const char* kFaultBitNames[16] = {
    "tension-low",     "tension-high",     "tension-sensor", "over-current", "length-range", "cable-cut",
    "tension-current", "over-temperature", "bus-voltage",    "driver",       "encoder",      "setpoint-timeout",
    "loop-timing",     "e-stop",           "self-test",      "config"};

// Node indices on a platform's bus(es).
inline constexpr std::uint8_t kReelsPerPlatform = 8U;
inline constexpr std::uint8_t kFtNode = 8U;
inline constexpr std::uint8_t kImuNode = 9U;

}  // namespace cdli::protocol
