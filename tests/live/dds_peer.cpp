// SPDX-License-Identifier: Apache-2.0
// cdli-live-dds-peer: one side of the DDS partition test. It publishes PlatformState for its
// platform every 10 ms (the bridge's topic and QoS: automatic liveliness, 50 ms lease) and prints
// each change of the number of live PlatformState writers it sees (its own included), stamped
// with CLOCK_MONOTONIC (shared by every network namespace):
//   alive N T_NS
//   cdli-live-dds-peer --platform K --run-for-s S
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>

#include "Machine.h"
#include "cdli/dds/node.hpp"
#include "cdli/rt/periodic.hpp"

int main(int argc, char** argv) {
  int platform = 0;
  double run_for_s = 10.0;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--platform") {
      platform = std::atoi(argv[i + 1]);
    } else if (a == "--run-for-s") {
      run_for_s = std::atof(argv[i + 1]);
    } else {
      std::fprintf(stderr, "usage: cdli-live-dds-peer --platform K --run-for-s S\n");
      return 2;
    }
  }
  cdli::dds::Node node;
  const std::string e = node.open(cdli::dds::NodeOptions{});
  if (!e.empty()) {
    std::fprintf(stderr, "cdli-live-dds-peer: %s\n", e.c_str());
    return 1;
  }
  (void)node.reader(cdli::dds::Topic::kPlatformState);
  const std::int64_t t0 = cdli::rt::mono_ns();
  int last = -1;
  cdli_msg_PlatformState s{};
  s.platform = static_cast<std::uint8_t>(platform);
  s.q_wxyz[0] = 1.0;
  while (static_cast<double>(cdli::rt::mono_ns() - t0) * 1e-9 < run_for_s) {
    s.stamp_ns = cdli::rt::mono_ns();
    (void)node.write(cdli::dds::Topic::kPlatformState, &s);
    const int n = node.alive_writers(cdli::dds::Topic::kPlatformState);
    if (n != last) {
      std::printf("alive %d %lld\n", n, static_cast<long long>(cdli::rt::mono_ns()));
      std::fflush(stdout);
      last = n;
    }
    std::array<cdli_msg_PlatformState, 8> in{};
    (void)node.take(cdli::dds::Topic::kPlatformState, in.data(), sizeof(cdli_msg_PlatformState), 8);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return 0;
}
