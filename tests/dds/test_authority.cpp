// SPDX-License-Identifier: Apache-2.0
// Operator authority: HMAC-SHA256 against the RFC 4231 vectors (an independent oracle), signed
// commands accepted once, and every forgery, tamper, expiry and replay refused; the token file
// created 0600 and a group-readable one refused.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstring>
#include <fstream>
#include <string>

#include "cdli/dds/authority.hpp"
#include "cdli/dds/node.hpp"

using namespace cdli::dds;

TEST(Hmac, Rfc4231TestCases1And2) {
  std::uint8_t key1[20];
  std::memset(key1, 0x0b, sizeof(key1));
  const char* msg1 = "Hi There";
  const Mac m1 = hmac_sha256(key1, sizeof(key1), reinterpret_cast<const std::uint8_t*>(msg1), 8);
  EXPECT_EQ(to_hex(m1.data(), m1.size()), "b0344c61d8db38535ca8afceaf0bf12b881dc200c9833da726e9376c2e32cff7");
  const char* key2 = "Jefe";
  const char* msg2 = "what do ya want for nothing?";
  const Mac m2 = hmac_sha256(reinterpret_cast<const std::uint8_t*>(key2), 4,
                             reinterpret_cast<const std::uint8_t*>(msg2), std::strlen(msg2));
  EXPECT_EQ(to_hex(m2.data(), m2.size()), "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843");
}

namespace {
Token test_token() {
  Token t{};
  for (std::size_t i = 0; i < t.size(); ++i) t[i] = static_cast<std::uint8_t>(i * 13 + 1);
  return t;
}
cdli_msg_Command arm_cmd() {
  cdli_msg_Command c{};
  c.op = static_cast<std::uint8_t>(CommandOp::kArm);
  c.platform = 255;
  c.node = 255;
  return c;
}
constexpr std::int64_t kNow = 1'800'000'000'000'000'000LL;
constexpr std::int64_t kS = 1'000'000'000LL;
}  // namespace

TEST(Authority, SignedArmIsAcceptedOnceAndItsReplayRefused) {
  const Token tok = test_token();
  Verifier v(tok);
  cdli_msg_Command c = arm_cmd();
  sign(tok, 42U, kNow + 2 * kS, c);
  EXPECT_EQ(v.check(c, kNow), Verdict::kOk);
  EXPECT_EQ(v.check(c, kNow + kS), Verdict::kReplayed);
  EXPECT_EQ(v.check(c, kNow + 3 * kS), Verdict::kExpired);  // and expired after its expiry
}

TEST(Authority, ForgedTamperedExpiredAndFarFutureAreRefused) {
  const Token tok = test_token();
  Verifier v(tok);
  cdli_msg_Command unsigned_cmd = arm_cmd();
  unsigned_cmd.nonce = 1;
  unsigned_cmd.expiry_ns = kNow + kS;
  EXPECT_EQ(v.check(unsigned_cmd, kNow), Verdict::kBadMac);

  Token other = tok;
  other[0] ^= 1U;
  cdli_msg_Command forged = arm_cmd();
  sign(other, 2U, kNow + kS, forged);
  EXPECT_EQ(v.check(forged, kNow), Verdict::kBadMac);

  cdli_msg_Command tampered = arm_cmd();
  tampered.op = static_cast<std::uint8_t>(CommandOp::kParamSet);
  std::strcpy(tampered.name, "tension.max_N");
  tampered.value = 100.0;
  sign(tok, 3U, kNow + kS, tampered);
  tampered.value = 5000.0;  // changed after signing
  EXPECT_EQ(v.check(tampered, kNow), Verdict::kBadMac);

  cdli_msg_Command expired = arm_cmd();
  sign(tok, 4U, kNow - 1, expired);
  EXPECT_EQ(v.check(expired, kNow), Verdict::kExpired);

  cdli_msg_Command far = arm_cmd();
  sign(tok, 5U, kNow + 3600 * kS, far);
  EXPECT_EQ(v.check(far, kNow), Verdict::kTooFarAhead);
}

TEST(Authority, EStopAndDisableNeedNoTokenButArmingOpsDo) {
  Verifier v(test_token());
  cdli_msg_Command c{};
  c.op = static_cast<std::uint8_t>(CommandOp::kEStop);
  EXPECT_EQ(v.check(c, kNow), Verdict::kNoAuthorityNeeded);
  c.op = static_cast<std::uint8_t>(CommandOp::kDisable);
  EXPECT_EQ(v.check(c, kNow), Verdict::kNoAuthorityNeeded);
  for (const CommandOp op : {CommandOp::kArm, CommandOp::kActivate, CommandOp::kClearFaults, CommandOp::kSetMode,
                             CommandOp::kParamSet, CommandOp::kParamSave, CommandOp::kReset}) {
    c.op = static_cast<std::uint8_t>(op);
    EXPECT_EQ(v.check(c, kNow), Verdict::kBadMac) << static_cast<int>(op);
  }
}

// A flood of valid commands cannot push a remembered nonce out and make its replay acceptable.
TEST(Authority, FloodIsRateLimitedInsteadOfForgettingNonces) {
  const Token tok = test_token();
  Verifier v(tok);
  cdli_msg_Command first = arm_cmd();
  sign(tok, 1000U, kNow + 5 * kS, first);
  ASSERT_EQ(v.check(first, kNow), Verdict::kOk);
  int limited = 0;
  for (std::uint64_t i = 0; i < 400; ++i) {
    cdli_msg_Command c = arm_cmd();
    sign(tok, 2000U + i, kNow + 5 * kS, c);
    if (v.check(c, kNow) == Verdict::kRateLimited) ++limited;
  }
  EXPECT_GT(limited, 0);
  EXPECT_EQ(v.check(first, kNow), Verdict::kReplayed);
}

TEST(Token, CreatedWith0600ReusedAndGroupReadableRefused) {
  const std::string dir = "/tmp/cdli-token-test-" + std::to_string(getpid());
  const std::string path = dir + "/operator.token";
  Token a{}, b{};
  bool created = false;
  ASSERT_EQ(load_or_create_token(path, a, created), "");
  EXPECT_TRUE(created);
  struct stat st {};
  ASSERT_EQ(stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777U, 0600U);
  ASSERT_EQ(load_or_create_token(path, b, created), "");
  EXPECT_FALSE(created);
  EXPECT_EQ(a, b);
  ASSERT_EQ(chmod(path.c_str(), 0640), 0);
  const std::string err = load_or_create_token(path, b, created);
  EXPECT_NE(err.find("readable by group or others (mode 640)"), std::string::npos) << err;
  ASSERT_EQ(chmod(path.c_str(), 0600), 0);
  {
    std::ofstream f(path, std::ios::trunc);
    f << "not-hex\n";
  }
  EXPECT_NE(load_or_create_token(path, b, created).find("not a 64-digit hex token"), std::string::npos);
  (void)unlink(path.c_str());
  (void)rmdir(dir.c_str());
}
