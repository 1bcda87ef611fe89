// SPDX-License-Identifier: Apache-2.0
#pragma once
// Operator authority for arming commands. The dashboard generates a 32-byte operator token at
// first start (stored 0600, printed once); an arming command carries HMAC-SHA256(token,
// canonical bytes of op, platform, node, name, value, nonce, expiry). The bridge checks the HMAC,
// the expiry and that the nonce was not seen before, so that no DDS participant can arm the
// machine without the token, and a recorded command cannot be replayed.
#include <array>
#include <cstdint>
#include <string>

#include "Machine.h"

namespace cdli::dds {

using Token = std::array<std::uint8_t, 32>;
using Mac = std::array<std::uint8_t, 32>;

// HMAC-SHA256 (OpenSSL).
[[nodiscard]] Mac hmac_sha256(const std::uint8_t* key, std::size_t key_len, const std::uint8_t* msg,
                              std::size_t msg_len);

// Reads the token file, or creates it (random, mode 0600, parent directories 0700) when absent.
// `created` tells whether it was made now (the caller prints it once). Refuses a file readable
// by group or others. Empty string on success.
[[nodiscard]] std::string load_or_create_token(const std::string& path, Token& out, bool& created);
[[nodiscard]] std::string to_hex(const std::uint8_t* p, std::size_t n);
[[nodiscard]] bool from_hex(const std::string& hex, Token& out);

// Fills nonce, expiry (now + ttl, CLOCK_REALTIME ns) and the HMAC of `cmd`.
void sign(const Token& token, std::uint64_t nonce, std::int64_t expiry_ns, cdli_msg_Command& cmd);

enum class Verdict : std::uint8_t {
  kOk = 0,
  kNoAuthorityNeeded,
  kBadMac,
  kExpired,
  kTooFarAhead,
  kReplayed,
  kRateLimited
};
[[nodiscard]] const char* to_string(Verdict v) noexcept;

// The bridge's side: a bounded memory of recent nonces (their expiry bounds how long one must
// be remembered; a command whose expiry is more than max_ttl ahead is refused).
class Verifier {
 public:
  explicit Verifier(const Token& token, std::int64_t max_ttl_ns = 10'000'000'000LL)
      : token_(token), max_ttl_ns_(max_ttl_ns) {}
  [[nodiscard]] Verdict check(const cdli_msg_Command& cmd, std::int64_t now_ns);

 private:
  static constexpr std::size_t kRemember = 256;
  Token token_;
  std::int64_t max_ttl_ns_;
  struct Seen {
    std::uint64_t nonce{0};
    std::int64_t expiry_ns{0};
  };
  std::array<Seen, kRemember> seen_{};
  std::size_t next_{0};
};

}  // namespace cdli::dds
