// SPDX-License-Identifier: Apache-2.0
// The bridge's DDS thread waits on a waitset (cdli/bridge/dds_waiter.hpp), not a sleep: a sample
// on an attached reader ends the wait, stop() ends it, and only the deadline otherwise; the
// bridge's contact readers are found and attached, so a contact set published by the VEM's
// publisher wakes the DDS thread (counted) and reaches the 1 kHz thread, whose age of it is
// recorded. No timing bound: the deadlines are 10 s, so a wait that returns early can only have
// been woken. The old poll mode is the comparison: the same sets arrive without a single wake.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "ContactSet.h"
#include "cdli/bridge/bridge.hpp"
#include "cdli/bridge/dds_waiter.hpp"
#include "cdli/haptics/contact_dds.hpp"
#include "cdli/mechanics/geometry.hpp"
#include "cdli/rt/periodic.hpp"
#include "cdli/vem/vem.hpp"

using namespace cdli;
using Clock = std::chrono::steady_clock;

namespace {

constexpr std::int64_t kLongNs = 10'000'000'000LL;

std::string unique_machine(const char* what) {
  return std::string("bridge-dds-") + what + "-" + std::to_string(getpid());
}

// A participant with one contact-set topic, a writer and a reader on it, in a partition of its own.
struct Loop {
  dds_entity_t pp{0}, topic{0}, reader{0}, writer{0};
  explicit Loop(const std::string& name) {
    pp = dds_create_participant(DDS_DOMAIN_DEFAULT, nullptr, nullptr);
    topic = dds_create_topic(pp, &cdli_haptics_msg_ContactSet_desc, name.c_str(), nullptr, nullptr);
    dds_qos_t* q = dds_create_qos();
    dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
    reader = dds_create_reader(pp, topic, q, nullptr);
    writer = dds_create_writer(pp, topic, q, nullptr);
    dds_delete_qos(q);
  }
  ~Loop() { (void)dds_delete(pp); }
  int take() {
    void* buf[4] = {};
    dds_sample_info_t info[4];
    const dds_return_t n = dds_take(reader, buf, info, 4, 4);
    if (n > 0) (void)dds_return_loan(reader, buf, n);
    return n;
  }
};

cdli_haptics_msg_ContactSet heartbeat_set(std::uint8_t foot, std::uint32_t seq) {
  cdli_haptics_msg_ContactSet s{};
  s.foot = foot;
  s.seq = seq;
  s.material_id = 1;
  s.stamp_ns = rt::mono_ns();
  return s;
}

}  // namespace

TEST(DdsWaiter, ASampleOnAnAttachedReaderEndsTheWaitLongBeforeItsDeadline) {
  Loop l("cdli_test_waiter_" + std::to_string(getpid()));
  ASSERT_GT(l.reader, 0);
  ASSERT_GT(l.writer, 0);
  bridge::DdsWaiter w;
  ASSERT_EQ(w.open(), "");
  ASSERT_EQ(w.add_reader(l.reader, "test"), "");
  // GIVEN nothing pending WHEN waiting 50 ms THEN the deadline ends it.
  EXPECT_EQ(w.wait_until(rt::mono_ns() + 50'000'000LL), bridge::DdsWaiter::Wake::kTimeout);
  EXPECT_EQ(w.timeouts(), 1U);
  // WHEN a sample is written while the thread waits 10 s THEN it wakes with kData.
  std::thread pub([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    const cdli_haptics_msg_ContactSet s = heartbeat_set(0, 1);
    EXPECT_EQ(dds_write(l.writer, &s), DDS_RETCODE_OK);
  });
  const auto t0 = Clock::now();
  const bridge::DdsWaiter::Wake got = w.wait_until(rt::mono_ns() + kLongNs);
  const double waited_s = std::chrono::duration<double>(Clock::now() - t0).count();
  pub.join();
  EXPECT_EQ(got, bridge::DdsWaiter::Wake::kData);
  EXPECT_LT(waited_s, 5.0);
  EXPECT_EQ(w.data_wakes(), 1U);
  EXPECT_EQ(l.take(), 1);
  // Taken: the read condition is no longer triggered, so the next wait times out again.
  EXPECT_EQ(w.wait_until(rt::mono_ns() + 20'000'000LL), bridge::DdsWaiter::Wake::kTimeout);
  EXPECT_EQ(w.errors(), 0U);
}

TEST(DdsWaiter, StopFromAnotherThreadEndsTheWaitAndEveryLaterOne) {
  Loop l("cdli_test_waiter_stop_" + std::to_string(getpid()));
  bridge::DdsWaiter w;
  ASSERT_EQ(w.open(), "");
  ASSERT_EQ(w.add_reader(l.reader, "test"), "");
  std::thread stopper([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    w.stop();
  });
  const auto t0 = Clock::now();
  const bridge::DdsWaiter::Wake got = w.wait_until(rt::mono_ns() + kLongNs);
  const double waited_s = std::chrono::duration<double>(Clock::now() - t0).count();
  stopper.join();
  EXPECT_EQ(got, bridge::DdsWaiter::Wake::kStop);
  EXPECT_LT(waited_s, 5.0);
  EXPECT_EQ(w.wait_until(rt::mono_ns() + kLongNs), bridge::DdsWaiter::Wake::kStop);
}

TEST(DdsWaiter, BadReaderIsARefusalNamingIt) {
  bridge::DdsWaiter w;
  EXPECT_NE(w.add_reader(1, "before open"), "");
  ASSERT_EQ(w.open(), "");
  const std::string e = w.add_reader(123456789, "contacts left");
  EXPECT_NE(e.find("contacts left"), std::string::npos) << e;
}

TEST(DdsWaiter, FindReadersFindsOnlyTheReadersOfThatTopic) {
  Loop a("cdli_test_find_a_" + std::to_string(getpid()));
  const dds_entity_t other_topic =
      dds_create_topic(a.pp, &cdli_haptics_msg_ContactSet_desc, "cdli_test_find_other", nullptr, nullptr);
  ASSERT_GT(other_topic, 0);
  ASSERT_GT(dds_create_reader(a.pp, other_topic, nullptr, nullptr), 0);
  std::array<dds_entity_t, 4> found{};
  const std::string name = "cdli_test_find_a_" + std::to_string(getpid());
  ASSERT_EQ(bridge::find_readers(a.pp, name.c_str(), found.data(), found.size()), 1);
  EXPECT_EQ(found[0], a.reader);  // the writer on the same topic is not a reader
  EXPECT_EQ(bridge::find_readers(a.pp, "no_such_topic", found.data(), found.size()), 0);
}

namespace {

// A bridge on in-memory buses (no reel answers: it stays in SELF_TEST, which does not matter to
// the contact path) with its DDS thread, and the VEM's publisher in the same partition.
void run_bridge_contacts(int poll_ms, std::uint64_t& data_wakes, std::uint64_t& taken, double& stop_s) {
  const std::string m = unique_machine(poll_ms > 0 ? "poll" : "wait");
  bridge::BridgeOptions opt;
  opt.config_path = mech::default_config_path();
  for (std::size_t b = 0; b < 4; ++b) opt.buses[b] = "mem:" + m + "-" + std::to_string(b);
  opt.machine = m;
  opt.rt.lock_memory = false;
  opt.rt.fifo_priority = 0;
  opt.control.require_sensors = false;
  opt.dds_poll_ms = poll_ms;
  bridge::Bridge br;
  ASSERT_EQ(br.open(opt), "");
  br.start();
  haptics::ContactDds vem;
  std::string err;
  ASSERT_TRUE(vem.open(DDS_DOMAIN_DEFAULT, true, false, err, m)) << err;
  ASSERT_TRUE(vem.wait_matched(0, 10000));
  ASSERT_TRUE(vem.wait_matched(1, 10000));
  // The material the sets name, as the VEM sends it first (reliable, transient-local).
  cdli_haptics_msg_Material mat{1, 0, 1e5F, 300.0F, 0.0F, 0.6F, 0.5F, 0.3F};
  cdli_haptics_msg_MaterialTable table{1, {1, 1, &mat, false}};
  ASSERT_TRUE(vem.write(table));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  for (std::uint32_t k = 1; k <= 40; ++k) {
    for (std::uint8_t f = 0; f < 2; ++f) ASSERT_TRUE(vem.write(heartbeat_set(f, k)));
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  // The age summary is refreshed every 100 cycles.
  rt::LatencySummary age;
  const auto end = Clock::now() + std::chrono::seconds(20);
  while (Clock::now() < end && !(br.contact_age(age) && age.count >= 40U)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  taken = age.count;
  data_wakes = br.dds_data_wakes();
  EXPECT_EQ(br.dds_wait_errors(), 0U);
  EXPECT_GE(age.p50_us, 0.0);
  EXPECT_LT(age.max_us, 1e6);
  const auto t0 = Clock::now();
  br.stop();
  stop_s = std::chrono::duration<double>(Clock::now() - t0).count();
}

}  // namespace

TEST(BridgeDds, ContactSetsWakeTheDdsThreadAndReachTheRealTimeThread) {
  std::uint64_t wakes = 0, taken = 0;
  double stop_s = 0.0;
  run_bridge_contacts(0, wakes, taken, stop_s);
  // Every set of both feet (80) is valid and newer than the last: at least 40 were taken by the
  // 1 kHz thread (two sets of one foot within one cycle keep only the newer).
  EXPECT_GE(taken, 40U);
  EXPECT_GE(wakes, 1U);  // woken by the samples, not only by its 1 ms outputs
  EXPECT_LT(stop_s, 5.0);
}

TEST(BridgeDds, PollModeTakesTheSameSetsWithoutAWaitset_TheComparison) {
  std::uint64_t wakes = 0, taken = 0;
  double stop_s = 0.0;
  run_bridge_contacts(1, wakes, taken, stop_s);
  EXPECT_GE(taken, 40U);
  EXPECT_EQ(wakes, 0U);
  EXPECT_LT(stop_s, 5.0);
}

// The contact-set age counts full samples only (a heartbeat's stamp is its full sample's, up to
// 100 ms old). By hand: a full sample, its heartbeats (+1, +2 ns) are not, the next full is, a
// restarted VEM's older stamp is. Oracle: the VEM itself, a still foot on the floor queried at
// 200 Hz for 1 s: the stamps of what it sends, fed in order, give exactly its own count of full
// samples (a full, heartbeats every 10 ms, a refresh every 100 ms).
TEST(BridgeContactAge, HeartbeatsAreNotCountedAsFreshContactSets) {
  std::int64_t last = bridge::kNoFullSample;
  EXPECT_TRUE(bridge::full_sample(5'000'000, last));
  EXPECT_FALSE(bridge::full_sample(5'000'001, last));
  EXPECT_FALSE(bridge::full_sample(5'000'002, last));
  EXPECT_TRUE(bridge::full_sample(10'000'000, last));
  EXPECT_TRUE(bridge::full_sample(1'000, last));  // a restarted VEM: its stamps start over

  std::string err;
  auto scene = vem::load_scene(std::string(CDLI_SCENE_DIR) + "/floor.yaml", err);
  ASSERT_TRUE(scene) << err;
  vem::Vem v(*scene);
  Eigen::Isometry3d left = Eigen::Isometry3d::Identity();
  left.translation() = Eigen::Vector3d(0.0, 0.1, -0.001);
  Eigen::Isometry3d right = Eigen::Isometry3d::Identity();
  right.translation() = Eigen::Vector3d(0.0, -0.3, 1.0);
  std::int64_t seen = bridge::kNoFullSample;
  int full_by_stamp = 0, full_by_vem = 0, heartbeats = 0;
  for (int k = 0; k < 200; ++k) {
    const vem::VemOutput& o = v.step(k * 5'000'000LL, {left, right}, Eigen::Isometry3d::Identity());
    if (!o.send[0]) continue;
    if (o.kind[0] == vem::SampleKind::kFull) ++full_by_vem;
    if (o.kind[0] == vem::SampleKind::kHeartbeat) ++heartbeats;
    if (bridge::full_sample(o.set[0].stamp_ns, seen)) ++full_by_stamp;
  }
  EXPECT_GE(heartbeats, 50);
  EXPECT_GE(full_by_vem, 9);
  EXPECT_EQ(full_by_stamp, full_by_vem);
}

// The contact-age statistics (rt::LatencyStats): the published copy is the owner's summary, and
// its percentiles agree with a brute-force sort of the same samples to the 1 us bin width.
TEST(BridgeContactAge, PublishedPercentilesMatchABruteForceSortToTheBinWidth) {
  rt::LatencyStats st;
  rt::LatencySummary s;
  EXPECT_FALSE(st.published(s));  // nothing published yet
  std::vector<double> v;
  std::uint32_t x = 12345U;
  for (int i = 0; i < 5000; ++i) {
    x = x * 1664525U + 1013904223U;  // LCG: a spread of ages 0-2000 us
    const double us = static_cast<double>(x % 2000000U) * 1e-3;
    v.push_back(us);
    st.record(us);
  }
  st.publish();
  ASSERT_TRUE(st.published(s));
  EXPECT_EQ(s.count, 5000U);
  std::sort(v.begin(), v.end());
  for (const auto& [q, got] : {std::pair{0.5, s.p50_us}, std::pair{0.99, s.p99_us}, std::pair{0.999, s.p999_us}}) {
    const double want = v[static_cast<std::size_t>(std::ceil(q * 5000.0)) - 1U];
    EXPECT_NEAR(got, want, 1.0) << "q " << q;
  }
  EXPECT_DOUBLE_EQ(s.max_us, v.back());
  // Records after the publication are not seen until the next one.
  st.record(1.0);
  ASSERT_TRUE(st.published(s));
  EXPECT_EQ(s.count, 5000U);
}
