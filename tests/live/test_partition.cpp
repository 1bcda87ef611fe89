// SPDX-License-Identifier: Apache-2.0
// A DDS partition between two network namespaces joined by a veth pair (addresses 10.231.0.1/2,
// created and removed here; nothing else is touched): one peer per namespace publishes
// PlatformState with the bridge's QoS (automatic liveliness, 50 ms lease) and watches the other's
// writer. WHEN the link goes down THEN each side loses the other's liveliness within the lease
// (plus the detection granularity), which is what the bridge (ContactSet/VEM watchdog) and the
// dashboard (PlatformState liveliness) react to (docs/hazards.md, "DDS partition").
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "cdli/rt/periodic.hpp"

namespace {

int sh(const std::string& cmd) {
  return std::system((cmd + " >/dev/null 2>&1").c_str());
}

// The first "alive N T" line with N == n and T >= from_ns; -1 if none.
long long first_alive(const std::string& path, int n, long long from_ns) {
  std::ifstream f(path);
  std::string word;
  int count = 0;
  long long t = 0;
  while (f >> word >> count >> t) {
    if (word == "alive" && count == n && t >= from_ns) return t;
  }
  return -1;
}

struct Netns {
  std::string a, b, va, vb;
  bool ok{false};
  Netns() {
    const std::string id = std::to_string(getpid() % 100000);
    a = "cdlitA" + id;
    b = "cdlitB" + id;
    va = "vcd" + id + "a";
    vb = "vcd" + id + "b";
    ok = sh("ip netns add " + a) == 0 && sh("ip netns add " + b) == 0 &&
         sh("ip link add " + va + " type veth peer name " + vb) == 0 && sh("ip link set " + va + " netns " + a) == 0 &&
         sh("ip link set " + vb + " netns " + b) == 0 && sh("ip -n " + a + " addr add 10.231.0.1/24 dev " + va) == 0 &&
         sh("ip -n " + b + " addr add 10.231.0.2/24 dev " + vb) == 0 &&
         sh("ip -n " + a + " link set " + va + " up") == 0 && sh("ip -n " + b + " link set " + vb + " up") == 0 &&
         sh("ip -n " + a + " link set lo up") == 0 && sh("ip -n " + b + " link set lo up") == 0;
  }
  ~Netns() {
    (void)sh("ip netns del " + a);  // the veth pair goes with its namespaces
    (void)sh("ip netns del " + b);
  }
};

std::string config(const std::string& dir, const std::string& self, const std::string& peer) {
  const std::string path = dir + "/cyclonedds-" + self + ".xml";
  std::ofstream o(path);
  o << "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n"
       "<CycloneDDS xmlns=\"https://cdds.io/config\"><Domain Id=\"any\"><General><Interfaces>"
       "<NetworkInterface address=\""
    << self
    << "\" /></Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery>"
       "<ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>9</MaxAutoParticipantIndex>"
       "<Peers><Peer address=\""
    << peer << "\" /></Peers></Discovery></Domain></CycloneDDS>\n";
  return path;
}

}  // namespace

TEST(LivePartition, VethNetnsPairLosesLivelinessOnBothSidesWithinTheLease) {
  ASSERT_EQ(geteuid(), 0U) << "network namespaces need root (CAP_NET_ADMIN)";
  Netns ns;
  ASSERT_TRUE(ns.ok) << "could not create the namespaces and the veth pair";
  const std::string dir = "/tmp/cdli-partition-" + std::to_string(getpid());
  (void)sh("mkdir -p " + dir);
  const std::string ca = config(dir, "10.231.0.1", "10.231.0.2");
  const std::string cb = config(dir, "10.231.0.2", "10.231.0.1");
  const std::string la = dir + "/a.log";
  const std::string lb = dir + "/b.log";
  const std::string peer = CDLI_DDS_PEER_BIN;
  const std::string run_a = "ip netns exec " + ns.a + " env CYCLONEDDS_URI=file://" + ca + " " + peer +
                            " --platform 0 --run-for-s 12 > " + la;
  const std::string run_b = "ip netns exec " + ns.b + " env CYCLONEDDS_URI=file://" + cb + " " + peer +
                            " --platform 1 --run-for-s 12 > " + lb;
  std::thread ta([&] { (void)std::system(run_a.c_str()); });
  std::thread tb([&] { (void)std::system(run_b.c_str()); });
  // GIVEN both peers see each other (two live writers: their own and the other's).
  bool joined = false;
  for (int i = 0; i < 800 && !joined; ++i) {
    joined = first_alive(la, 2, 0) >= 0 && first_alive(lb, 2, 0) >= 0;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_TRUE(joined) << "the peers never discovered each other over the veth pair";
  if (joined) {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    // WHEN the link goes down.
    const long long t_cut = cdli::rt::mono_ns();
    EXPECT_EQ(sh("ip -n " + ns.a + " link set " + ns.va + " down"), 0);
    long long ta_lost = -1;
    long long tb_lost = -1;
    for (int i = 0; i < 300 && (ta_lost < 0 || tb_lost < 0); ++i) {
      ta_lost = first_alive(la, 1, t_cut);
      tb_lost = first_alive(lb, 1, t_cut);
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    EXPECT_GE(ta_lost, 0) << "side A never lost B's liveliness";
    EXPECT_GE(tb_lost, 0) << "side B never lost A's liveliness";
    const double ma = static_cast<double>(ta_lost - t_cut) * 1e-6;
    const double mb = static_cast<double>(tb_lost - t_cut) * 1e-6;
    std::printf("[ live ] DDS partition: liveliness lost on side A after %.1f ms, side B after %.1f ms (lease 50 ms)\n",
                ma, mb);
    // THEN within the lease plus the peers' 2 ms polling and the loaded machine's scheduling.
    EXPECT_LT(ma, 150.0);
    EXPECT_LT(mb, 150.0);
  }
  // The peers end with their namespaces' processes.
  (void)sh("ip netns pids " + ns.a + " | xargs -r kill");
  (void)sh("ip netns pids " + ns.b + " | xargs -r kill");
  ta.join();
  tb.join();
  (void)sh("rm -rf " + dir);
}
