// SPDX-License-Identifier: Apache-2.0
// The live system's topics on loopback: every topic round-trips field for field with the QoS of
// the one table; two machines' partitions do not see each other; a killed publisher process is
// detected through liveliness (not the deadline); sample sizes against their budgets.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <thread>

#include "cdli/dds/node.hpp"

extern char** environ;

using namespace cdli::dds;
using Clock = std::chrono::steady_clock;

namespace {

std::string unique_machine(const char* tag) {
  return std::string(tag) + "-" + std::to_string(getpid());
}

template <typename Pred>
bool wait_for(Pred p, int timeout_ms) {
  const auto end = Clock::now() + std::chrono::milliseconds(timeout_ms);
  while (Clock::now() < end) {
    if (p()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return p();
}

cdli_msg_PlatformState platform_sample() {
  cdli_msg_PlatformState s{};
  s.platform = 1;
  s.stamp_ns = 123456789;
  s.host_state = 4;
  s.p_m = {0.1, -0.2, 0.7};
  s.q_wxyz[0] = 1.0;
  for (int i = 0; i < 6; ++i) {
    s.h_a[i] = 10.0 * i - 3.0;
    s.h_r[i] = -2.5 * i;
    s.dof_class[i] = static_cast<std::uint8_t>(i % 3);
  }
  s.otd_margin_N = 412.5F;
  for (int i = 0; i < 8; ++i) s.tension_setpoint_N[i] = 30.0F + static_cast<float>(i) * 100.0F;
  s.hazards = 0x21;
  s.world_from_lab[0] = 1.0;
  s.world_from_lab[11] = 3.25;
  return s;
}

int run_peer(const char* machine) {
  Node n;
  NodeOptions o;
  o.machine = machine;
  if (!n.open(o).empty()) return 3;
  cdli_msg_PlatformState s = platform_sample();
  for (int i = 0; i < 30000; ++i) {  // ~60 s at most; the test kills it long before
    s.stamp_ns = i;
    (void)n.write(Topic::kPlatformState, &s);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return 0;
}

}  // namespace

TEST(DdsTopics, QosTableIsExplicitAndSane) {
  for (std::size_t i = 0; i < kTopics; ++i) {
    const TopicQos& q = qos_of(static_cast<Topic>(i));
    EXPECT_NE(q.name, nullptr);
    EXPECT_NE(q.type, nullptr);
    EXPECT_GE(q.depth, 1);
    // Durable topics must be reliable (transient-local over best effort loses the history).
    if (q.transient_local) {
      EXPECT_TRUE(q.reliable) << q.name;
    }
    // A state stream's lease is shorter than its deadline: liveliness detects a dead writer first.
    if (q.deadline_ms > 0) {
      EXPECT_GT(q.lease_ms, 0) << q.name;
      EXPECT_LT(q.lease_ms, q.deadline_ms) << q.name;
    }
  }
  EXPECT_TRUE(qos_of(Topic::kSafetyEvent).transient_local);
  EXPECT_TRUE(qos_of(Topic::kCommand).reliable);
  EXPECT_TRUE(needs_authority(CommandOp::kArm));
  EXPECT_TRUE(needs_authority(CommandOp::kParamSet));
  EXPECT_FALSE(needs_authority(CommandOp::kEStop));
  EXPECT_FALSE(needs_authority(CommandOp::kDisable));
  EXPECT_TRUE(needs_authority(static_cast<CommandOp>(200)));  // unknown: the strictest
}

TEST(DdsTopics, EveryTopicRoundTripsFieldForFieldOnLoopback) {
  Node a, b;
  NodeOptions o;
  o.machine = unique_machine("rt");
  ASSERT_EQ(a.open(o), "");
  ASSERT_EQ(b.open(o), "");
  // Readers first (volatile topics deliver only to matched readers).
  for (std::size_t i = 0; i < kTopics; ++i) ASSERT_GT(b.reader(static_cast<Topic>(i)), 0) << b.error();
  for (std::size_t i = 0; i < kTopics; ++i) ASSERT_GT(a.writer(static_cast<Topic>(i)), 0) << a.error();
  for (std::size_t i = 0; i < kTopics; ++i) {
    const auto t = static_cast<Topic>(i);
    ASSERT_TRUE(wait_for([&] { return a.matched(t) > 0; }, 5000)) << qos_of(t).name;
  }

  const cdli_msg_PlatformState ps = platform_sample();
  ASSERT_TRUE(a.write(Topic::kPlatformState, &ps)) << a.error();
  cdli_msg_PlatformState ps_in{};
  ASSERT_TRUE(wait_for([&] { return b.take(Topic::kPlatformState, &ps_in, sizeof(ps_in), 1) == 1; }, 3000));
  EXPECT_EQ(std::memcmp(&ps, &ps_in, sizeof(ps)), 0);

  cdli_msg_ReelEntry entries[8]{};
  for (int i = 0; i < 8; ++i) {
    entries[i].node = static_cast<std::uint8_t>(i);
    entries[i].tension_N = 100.0F + static_cast<float>(i);
    entries[i].config_hash = 0xC0FFEEU + static_cast<std::uint32_t>(i);
  }
  cdli_msg_ReelStates rs{};
  rs.platform = 0;
  rs.tau_min_N = 30.0F;
  rs.tau_max_N = 2000.0F;
  rs.reels = {8, 8, entries, false};
  ASSERT_TRUE(a.write(Topic::kReelStates, &rs));
  cdli_msg_ReelStates rs_in{};
  ASSERT_TRUE(wait_for([&] { return b.take(Topic::kReelStates, &rs_in, sizeof(rs_in), 1) == 1; }, 3000));
  ASSERT_EQ(rs_in.reels._length, 8U);
  for (int i = 0; i < 8; ++i) {
    EXPECT_EQ(std::memcmp(&rs_in.reels._buffer[i], &entries[i], sizeof(entries[i])), 0) << i;
  }
  dds_sample_free(&rs_in, &cdli_msg_ReelStates_desc, DDS_FREE_CONTENTS);

  char text[] = "reel 3: cable slack beyond 40 ms";
  cdli_msg_SafetyEvent ev{};
  ev.seq = 7;
  ev.severity = 2;
  ev.platform = 0;
  ev.reel = 3;
  ev.code = 0x104;
  std::memcpy(ev.text, text, sizeof(text));
  ASSERT_TRUE(a.write(Topic::kSafetyEvent, &ev));
  cdli_msg_SafetyEvent ev_in{};
  ASSERT_TRUE(wait_for([&] { return b.take(Topic::kSafetyEvent, &ev_in, sizeof(ev_in), 1) == 1; }, 3000));
  EXPECT_EQ(ev_in.code, 0x104);
  EXPECT_STREQ(ev_in.text, text);

  cdli_msg_Command cmd{};
  cmd.op = static_cast<std::uint8_t>(CommandOp::kParamSet);
  cmd.node = 5;
  std::strcpy(cmd.name, "safe.ramp_N_s");
  cmd.value = 1500.0;
  cmd.nonce = 0xABCDEF0123456789ULL;
  for (int i = 0; i < 32; ++i) cmd.hmac[i] = static_cast<std::uint8_t>(i * 7);
  ASSERT_TRUE(a.write(Topic::kCommand, &cmd));
  cdli_msg_Command cmd_in{};
  ASSERT_TRUE(wait_for([&] { return b.take(Topic::kCommand, &cmd_in, sizeof(cmd_in), 1) == 1; }, 3000));
  EXPECT_EQ(std::memcmp(&cmd, &cmd_in, sizeof(cmd)), 0);

  cdli_msg_Geometry g{};
  g.anchor_m[1][7][2] = 2.9;
  g.tau_max_N = 2000.0F;
  ASSERT_TRUE(a.write(Topic::kGeometry, &g));
  // Transient-local: a reader that joins after the write still gets the geometry.
  Node late;
  ASSERT_EQ(late.open(o), "");
  cdli_msg_Geometry g_in{};
  ASSERT_TRUE(wait_for([&] { return late.take(Topic::kGeometry, &g_in, sizeof(g_in), 1) == 1; }, 5000));
  EXPECT_EQ(std::memcmp(&g, &g_in, sizeof(g)), 0);
}

// Two CDLIs on one network: each machine's partition hides it from the other.
// GIVEN a bridge that wrote a command reply before it had matched a new client's reader (the
// discovery gap a fresh cdli-ctl meets) WHEN that reader matches afterwards THEN the reply still
// arrives: it is kept by the writer, not lost.
TEST(DdsTopics, CommandReplyWrittenBeforeTheClientsReaderMatchedStillReachesIt) {
  EXPECT_TRUE(qos_of(Topic::kCommandReply).transient_local);
  Node bridge, client;
  NodeOptions o;
  o.machine = unique_machine("reply");
  ASSERT_EQ(bridge.open(o), "");
  ASSERT_GT(bridge.writer(Topic::kCommandReply), 0) << bridge.error();
  cdli_msg_CommandReply rep{};
  rep.nonce = 0xDEC0DEU;
  rep.accepted = 0U;
  (void)std::snprintf(rep.text, sizeof(rep.text), "unknown parameter 'x'");
  ASSERT_TRUE(bridge.write(Topic::kCommandReply, &rep)) << bridge.error();
  ASSERT_EQ(client.open(o), "");
  ASSERT_GT(client.reader(Topic::kCommandReply), 0) << client.error();
  cdli_msg_CommandReply in{};
  ASSERT_TRUE(wait_for([&] { return client.take(Topic::kCommandReply, &in, sizeof(in), 1) == 1; }, 5000));
  EXPECT_EQ(in.nonce, rep.nonce);
  EXPECT_STREQ(in.text, rep.text);
}

TEST(DdsTopics, AnotherMachinesPartitionSeesNothing) {
  Node a, same, other;
  NodeOptions oa;
  oa.machine = unique_machine("left-hall");
  NodeOptions ob;
  ob.machine = unique_machine("right-hall");
  ASSERT_EQ(a.open(oa), "");
  ASSERT_EQ(same.open(oa), "");
  ASSERT_EQ(other.open(ob), "");
  ASSERT_GT(same.reader(Topic::kPlatformState), 0);
  ASSERT_GT(other.reader(Topic::kPlatformState), 0);
  ASSERT_TRUE(
      wait_for([&] { return a.writer(Topic::kPlatformState) > 0 && a.matched(Topic::kPlatformState) > 0; }, 5000));
  const cdli_msg_PlatformState ps = platform_sample();
  cdli_msg_PlatformState in{};
  int got_same = 0;
  int got_other = 0;
  for (int i = 0; i < 50; ++i) {
    ASSERT_TRUE(a.write(Topic::kPlatformState, &ps));
    std::this_thread::sleep_for(std::chrono::milliseconds(4));
    got_same += same.take(Topic::kPlatformState, &in, sizeof(in), 1);
    got_other += other.take(Topic::kPlatformState, &in, sizeof(in), 1);
  }
  EXPECT_GT(got_same, 0);
  EXPECT_EQ(got_other, 0);
  EXPECT_EQ(a.matched(Topic::kPlatformState), 1);  // only `same`
}

// GIVEN a bridge-like process publishing PlatformState WHEN it is killed with SIGKILL THEN the
// reader's liveliness drops to 0 writers (lease 50 ms), while the deadline alone would not tell.
TEST(DdsLiveliness, KilledPublisherProcessIsLostThroughLiveliness) {
  const std::string machine = unique_machine("kill");
  Node r;
  NodeOptions o;
  o.machine = machine;
  ASSERT_EQ(r.open(o), "");
  ASSERT_GT(r.reader(Topic::kPlatformState), 0);
  char self[4096];
  const ssize_t n = readlink("/proc/self/exe", self, sizeof(self) - 1);
  ASSERT_GT(n, 0);
  self[n] = '\0';
  std::string arg_machine = machine;
  char peer_flag[] = "--peer";
  char* argv[] = {self, peer_flag, arg_machine.data(), nullptr};
  pid_t pid = 0;
  ASSERT_EQ(posix_spawn(&pid, self, nullptr, nullptr, argv, environ), 0);
  const bool alive = wait_for([&] { return r.alive_writers(Topic::kPlatformState) == 1; }, 10000);
  if (!alive) {
    (void)kill(pid, SIGKILL);
    (void)waitpid(pid, nullptr, 0);
    FAIL() << "the peer never became alive";
  }
  ASSERT_EQ(kill(pid, SIGKILL), 0);
  const auto t0 = Clock::now();
  const bool lost = wait_for([&] { return r.alive_writers(Topic::kPlatformState) == 0; }, 5000);
  const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  (void)waitpid(pid, nullptr, 0);
  std::printf("[ dds ] killed publisher lost after %.1f ms (lease %lld ms)\n", ms,
              static_cast<long long>(qos_of(Topic::kPlatformState).lease_ms));
  EXPECT_TRUE(lost);
}

TEST(DdsTopics, SampleSizesAgainstTheirBudgets) {
  cdli_msg_PlatformState ps = platform_sample();
  cdli_msg_ReelEntry entries[8]{};
  cdli_msg_ReelStates rs{};
  rs.reels = {8, 8, entries, false};
  cdli_msg_SafetyEvent ev{};
  std::memset(ev.text, 'x', 96);
  ev.text[96] = '\0';
  const std::uint32_t s_ps = serialized_size(Topic::kPlatformState, &ps);
  const std::uint32_t s_rs = serialized_size(Topic::kReelStates, &rs);
  const std::uint32_t s_ev = serialized_size(Topic::kSafetyEvent, &ev);
  std::printf("[ dds ] PlatformState %u B, ReelStates %u B, SafetyEvent (full text) %u B\n", s_ps, s_rs, s_ev);
  // PlatformState goes to the VEM at >= 100 Hz beside the 512-byte contact sets: the same budget.
  EXPECT_LE(s_ps, 512U);
  EXPECT_LE(s_ev, 160U);
  EXPECT_GT(s_rs, 8U * 36U);  // every entry is on the wire
}

int main(int argc, char** argv) {
  if (argc == 3 && std::strcmp(argv[1], "--peer") == 0) return run_peer(argv[2]);
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
