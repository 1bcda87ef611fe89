// SPDX-License-Identifier: Apache-2.0
#include "candump.hpp"

#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace cdli::tools {

using namespace cdli::protocol;

std::string format_candump(const LogLine& l) {
  char head[96];
  const double secs = std::floor(l.timestamp_s);
  const auto usec = static_cast<long>(std::lround((l.timestamp_s - secs) * 1e6));
  (void)std::snprintf(head, sizeof(head), "(%.0f.%06ld) %s %03" PRIX32, secs, usec, l.iface.c_str(), l.frame.id);
  std::string s = head;
  if (l.frame.is_fd()) {
    unsigned flags = 0U;
    flags |= l.frame.brs() ? 1U : 0U;
    flags |= ((l.frame.flags & can::kFlagEsi) != 0U) ? 2U : 0U;
    char f[4];
    (void)std::snprintf(f, sizeof(f), "##%X", flags);
    s += f;
  } else {
    s += "#";
  }
  static constexpr char kHex[] = "0123456789ABCDEF";
  for (std::uint8_t i = 0U; i < l.frame.len; ++i) {
    s += kHex[l.frame.data[i] >> 4U];
    s += kHex[l.frame.data[i] & 0xFU];
  }
  return s;
}

namespace {
int hexval(char c) {
  if ((c >= '0') && (c <= '9')) return c - '0';
  if ((c >= 'a') && (c <= 'f')) return c - 'a' + 10;
  if ((c >= 'A') && (c <= 'F')) return c - 'A' + 10;
  return -1;
}
}  // namespace

bool parse_candump(std::string_view line, LogLine& out, std::string& error) {
  out = LogLine{};
  while (!line.empty() && ((line.back() == '\n') || (line.back() == '\r') || (line.back() == ' '))) {
    line.remove_suffix(1);
  }
  if (line.size() < 3U || line.front() != '(') {
    error = "expected '(timestamp) iface ID#data'";
    return false;
  }
  const auto close = line.find(')');
  if (close == std::string_view::npos) {
    error = "timestamp not closed with ')'";
    return false;
  }
  const std::string ts(line.substr(1, close - 1));
  char* end = nullptr;
  out.timestamp_s = std::strtod(ts.c_str(), &end);
  if (ts.empty() || (end == nullptr) || (*end != '\0')) {
    error = "bad timestamp '" + ts + "'";
    return false;
  }
  std::string_view rest = line.substr(close + 1);
  while (!rest.empty() && rest.front() == ' ') rest.remove_prefix(1);
  const auto sp = rest.find(' ');
  if (sp == std::string_view::npos || sp == 0U) {
    error = "missing interface name";
    return false;
  }
  out.iface = std::string(rest.substr(0, sp));
  rest = rest.substr(sp + 1);
  const auto hash = rest.find('#');
  if (hash == std::string_view::npos || hash == 0U) {
    error = "missing 'ID#'";
    return false;
  }
  const std::string_view id = rest.substr(0, hash);
  if (id.size() != 3U) {
    error = "only 11-bit IDs (3 hex digits) are used by cdli, got '" + std::string(id) + "'";
    return false;
  }
  std::uint32_t v = 0U;
  for (char c : id) {
    const int h = hexval(c);
    if (h < 0) {
      error = "bad hex in ID '" + std::string(id) + "'";
      return false;
    }
    v = (v << 4U) | static_cast<std::uint32_t>(h);
  }
  if (v > can::kMaxStdId) {
    error = "ID above 0x7FF";
    return false;
  }
  out.frame.id = v;
  std::string_view data = rest.substr(hash + 1);
  if (!data.empty() && data.front() == '#') {
    if (data.size() < 2U) {
      error = "CAN FD frame without its flags digit after '##'";
      return false;
    }
    const int fl = hexval(data[1]);
    if (fl < 0 || fl > 3) {
      error = "bad CAN FD flags digit";
      return false;
    }
    out.frame.flags = can::kFlagFd;
    if ((fl & 1) != 0) out.frame.flags = static_cast<std::uint8_t>(out.frame.flags | can::kFlagBrs);
    if ((fl & 2) != 0) out.frame.flags = static_cast<std::uint8_t>(out.frame.flags | can::kFlagEsi);
    data = data.substr(2);
  } else if (!data.empty() && (data.front() == 'R' || data.front() == 'r')) {
    error = "remote frames are not used by cdli";
    return false;
  }
  if ((data.size() % 2U) != 0U) {
    error = "odd number of hex digits in data";
    return false;
  }
  const std::size_t n = data.size() / 2U;
  if (n > can::kMaxFdLen) {
    error = "more than 64 data bytes";
    return false;
  }
  for (std::size_t i = 0U; i < n; ++i) {
    const int hi = hexval(data[2U * i]);
    const int lo = hexval(data[2U * i + 1U]);
    if (hi < 0 || lo < 0) {
      error = "bad hex in data";
      return false;
    }
    out.frame.data[i] = static_cast<std::uint8_t>((hi << 4) | lo);
  }
  out.frame.len = static_cast<std::uint8_t>(n);
  if (!can::is_valid_frame(out.frame)) {
    error = out.frame.is_fd() ? "length is not a CAN FD length (0-8, 12, 16, 20, 24, 32, 48, 64)"
                              : "classic frame longer than 8 bytes (use ## for CAN FD)";
    return false;
  }
  return true;
}

namespace {

// The heartbeat stream whose epoch protects frame `f` of message `m`.
std::uint32_t epoch_key(const MessageSpec& m, const Classified& c, const can::Frame& f) {
  if (find_role(m, FieldRole::kSender) != m.n_fields) {
    return spec(MsgId::HostHeartbeat).id_base + peek_sender(m, f);
  }
  if (c.id == MsgId::TensionSetpoints) {
    return spec(MsgId::HostHeartbeat).id_base + static_cast<std::uint32_t>(Sender::kBridge);
  }
  if (c.id == MsgId::FtWrench) {
    return spec(MsgId::NodeHeartbeat).id_base + kFtNode;
  }
  if (c.id == MsgId::ImuSample) {
    return spec(MsgId::NodeHeartbeat).id_base + kImuNode;
  }
  return spec(MsgId::NodeHeartbeat).id_base + c.node;
}

}  // namespace

std::string FrameDecoder::describe(const can::Frame& f) {
  const Classified c = classify(f.id);
  char buf[160];
  if (c.spec == nullptr) {
    (void)std::snprintf(buf, sizeof(buf), "unknown ID 0x%03" PRIX32 " (%u bytes)", f.id, static_cast<unsigned>(f.len));
    return buf;
  }
  const MessageSpec& m = *c.spec;
  std::string s = m.name;
  if (m.id_count > 1U) {
    (void)std::snprintf(buf, sizeof(buf), "[%u]", static_cast<unsigned>(c.node));
    s += buf;
  }
  std::uint16_t epoch = 0U;
  bool epoch_known = true;
  if (m.e2e == E2e::kExplicitEpoch) {
    epoch = static_cast<std::uint16_t>(peek_raw(m, f, find_role(m, FieldRole::kEpoch)));
  } else if (m.e2e == E2e::kImplicitEpoch) {
    const auto it = epochs_.find(epoch_key(m, c, f));
    epoch_known = (it != epochs_.end());
    epoch = epoch_known ? it->second : 0U;
  }
  double v[kMaxValues]{};
  CodecResult r = decode_values(m, f, epoch, v, value_count(m));
  bool crc_unverified = false;
  if (!epoch_known && r.status == CodecStatus::kBadCrc) {
    // No heartbeat seen yet for this sender: show the fields, flag the CRC as unverified.
    can::Frame copy = f;
    r = decode_values_unchecked(m, copy, v, value_count(m));
    crc_unverified = true;
  }
  if (!r.ok()) {
    s += " REJECTED: ";
    s += to_string(r.status);
    if (r.status == CodecStatus::kOutOfRange) {
      s += " in field ";
      s += m.fields[r.field].name;
    }
    return s;
  }
  if ((m.e2e == E2e::kExplicitEpoch) && (c.id != MsgId::EStop)) {
    epochs_[f.id] = epoch;
  }
  std::size_t vi = 0U;
  for (std::size_t k = 0U; k < m.n_fields; ++k) {
    const FieldSpec& fs = m.fields[k];
    s += " ";
    s += fs.name;
    s += "=";
    for (std::size_t e = 0U; e < fs.count; ++e, ++vi) {
      if (e > 0U) s += ",";
      const bool integral = (fs.scale == 1.0) && (fs.offset == 0.0) && (fs.wire != WireType::f32);
      if (fs.role == FieldRole::kCrc || fs.role == FieldRole::kEpoch || (integral && (fs.wire == WireType::u32))) {
        (void)std::snprintf(buf, sizeof(buf), "0x%" PRIX32, static_cast<std::uint32_t>(v[vi]));
      } else if (integral) {
        (void)std::snprintf(buf, sizeof(buf), "%.0f", v[vi]);
      } else {
        (void)std::snprintf(buf, sizeof(buf), "%.6g", v[vi]);
      }
      s += buf;
    }
    if (fs.unit[0] != '\0') {
      s += " ";
      s += fs.unit;
    }
  }
  if (crc_unverified) {
    s += " (crc unverified: no heartbeat of this sender seen yet)";
  }
  return s;
}

}  // namespace cdli::tools
