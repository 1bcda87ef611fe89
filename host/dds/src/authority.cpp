// SPDX-License-Identifier: Apache-2.0
#include "cdli/dds/authority.hpp"

#include <fcntl.h>
#include <openssl/hmac.h>
#include <openssl/rand.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "cdli/dds/node.hpp"

namespace cdli::dds {

namespace {

// The canonical bytes: fixed-width little-endian fields and the NUL-padded name, so that the
// dashboard (JavaScript-free: it signs on the server) and the bridge agree byte for byte.
std::size_t canonical(const cdli_msg_Command& c, std::uint8_t* out) {
  std::size_t n = 0;
  auto put = [&](const void* p, std::size_t len) {
    std::memcpy(out + n, p, len);
    n += len;
  };
  put(&c.op, 1);
  put(&c.platform, 1);
  put(&c.node, 1);
  put(&c.source, 1);
  put(c.name, sizeof(c.name));
  put(&c.value, sizeof(c.value));
  put(&c.nonce, sizeof(c.nonce));
  put(&c.expiry_ns, sizeof(c.expiry_ns));
  return n;
}
constexpr std::size_t kCanonicalMax = 4 + 32 + 8 + 8 + 8;

}  // namespace

Mac hmac_sha256(const std::uint8_t* key, std::size_t key_len, const std::uint8_t* msg, std::size_t msg_len) {
  Mac mac{};
  unsigned int len = 0;
  (void)HMAC(EVP_sha256(), key, static_cast<int>(key_len), msg, msg_len, mac.data(), &len);
  return mac;
}

std::string to_hex(const std::uint8_t* p, std::size_t n) {
  static const char kDigits[] = "0123456789abcdef";
  std::string s;
  s.reserve(2 * n);
  for (std::size_t i = 0; i < n; ++i) {
    s += kDigits[p[i] >> 4U];
    s += kDigits[p[i] & 15U];
  }
  return s;
}

bool from_hex(const std::string& hex, Token& out) {
  if (hex.size() != 2 * out.size()) return false;
  auto nib = [](char c) -> int {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
  };
  for (std::size_t i = 0; i < out.size(); ++i) {
    const int hi = nib(hex[2 * i]);
    const int lo = nib(hex[2 * i + 1]);
    if (hi < 0 || lo < 0) return false;
    out[i] = static_cast<std::uint8_t>((hi << 4) | lo);
  }
  return true;
}

std::string load_or_create_token(const std::string& path, Token& out, bool& created) {
  created = false;
  struct stat st {};
  if (stat(path.c_str(), &st) == 0) {
    if ((st.st_mode & 077U) != 0U) {
      char mode[8];
      (void)std::snprintf(mode, sizeof(mode), "%03o", static_cast<unsigned>(st.st_mode & 0777U));
      return path + ": readable by group or others (mode " + mode + "); chmod 600 it";
    }
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) return path + ": " + std::strerror(errno);
    char buf[80] = {};
    const ssize_t n = ::read(fd, buf, sizeof(buf) - 1);
    (void)::close(fd);
    std::string hex(buf, n > 0 ? static_cast<std::size_t>(n) : 0U);
    while (!hex.empty() && (hex.back() == '\n' || hex.back() == '\r' || hex.back() == ' ')) hex.pop_back();
    if (!from_hex(hex, out)) return path + ": not a 64-digit hex token";
    return {};
  }
  // Parent directory (one level), 0700.
  const std::size_t slash = path.rfind('/');
  if (slash != std::string::npos && slash > 0) {
    const std::string dir = path.substr(0, slash);
    if (mkdir(dir.c_str(), 0700) != 0 && errno != EEXIST) return dir + ": " + std::strerror(errno);
  }
  if (RAND_bytes(out.data(), static_cast<int>(out.size())) != 1) return "RAND_bytes failed: no entropy";
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) return path + ": " + std::strerror(errno);
  const std::string hex = to_hex(out.data(), out.size()) + "\n";
  const ssize_t w = ::write(fd, hex.data(), hex.size());
  const int rc = ::close(fd);
  if (w != static_cast<ssize_t>(hex.size()) || rc != 0) return path + ": short write";
  created = true;
  return {};
}

void sign(const Token& token, std::uint64_t nonce, std::int64_t expiry_ns, cdli_msg_Command& cmd) {
  cmd.nonce = nonce;
  cmd.expiry_ns = expiry_ns;
  std::uint8_t buf[kCanonicalMax];
  const std::size_t n = canonical(cmd, buf);
  const Mac mac = hmac_sha256(token.data(), token.size(), buf, n);
  std::memcpy(cmd.hmac, mac.data(), mac.size());
}

const char* to_string(Verdict v) noexcept {
  switch (v) {
    case Verdict::kOk:
      return "ok";
    case Verdict::kNoAuthorityNeeded:
      return "no authority needed";
    case Verdict::kBadMac:
      return "bad or missing operator signature";
    case Verdict::kExpired:
      return "expired";
    case Verdict::kTooFarAhead:
      return "expiry too far ahead";
    case Verdict::kReplayed:
      return "replayed nonce";
    case Verdict::kRateLimited:
      return "too many arming commands";
  }
  return "?";
}

Verdict Verifier::check(const cdli_msg_Command& cmd, std::int64_t now_ns) {
  if (!needs_authority(static_cast<CommandOp>(cmd.op))) return Verdict::kNoAuthorityNeeded;
  std::uint8_t buf[kCanonicalMax];
  const std::size_t n = canonical(cmd, buf);
  const Mac mac = hmac_sha256(token_.data(), token_.size(), buf, n);
  // Constant time: no early exit on the first differing byte.
  unsigned diff = 0U;
  for (std::size_t i = 0; i < mac.size(); ++i) diff |= static_cast<unsigned>(mac[i] ^ cmd.hmac[i]);
  if (diff != 0U) return Verdict::kBadMac;
  if (cmd.expiry_ns <= now_ns) return Verdict::kExpired;
  if (cmd.expiry_ns - now_ns > max_ttl_ns_) return Verdict::kTooFarAhead;
  for (const Seen& s : seen_) {
    if (s.nonce == cmd.nonce && s.expiry_ns > now_ns) return Verdict::kReplayed;
  }
  // Remember it until it expires. The slot reused is the oldest; if that one has not expired yet
  // (more than kRemember arming commands within max_ttl: no operator types that fast), refuse
  // rather than forget a nonce that could then be replayed.
  if (seen_[next_].expiry_ns > now_ns) return Verdict::kRateLimited;
  seen_[next_] = Seen{cmd.nonce, cmd.expiry_ns};
  next_ = (next_ + 1U) % kRemember;
  return Verdict::kOk;
}

}  // namespace cdli::dds
