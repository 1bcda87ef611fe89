// SPDX-License-Identifier: Apache-2.0
// The contact-set latency over Cyclone DDS on this machine: a publisher process (this program,
// re-executed with --role pub) writes the left foot's ContactSet, the VEM's type, size and QoS,
// at a fixed rate with its CLOCK_MONOTONIC stamp; this process takes them through a waitset and
// records now - stamp (one clock: both processes on one machine). Run beside ddsperf by
// scripts/bench.sh, so that the two measure the same loopback in the same run.
//
//   cdli-dds-latency [--rate-hz 200] [--seconds 10] [--points 8] [--domain N] [--json]
//
// Exit status: 0 with a report; 1 when the peer could not be started, nothing matched, or less
// than 90 % of the samples arrived; 2 on bad arguments. CYCLONEDDS_URI chooses the network
// (the repo's loopback config unless the user sets another).
#include <dds/dds.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <string>
#include <thread>
#include <vector>

#include "ContactSet.h"
#include "cdli/haptics/contact_dds.hpp"

namespace {

using cdli::haptics::ContactDds;
using cdli::haptics::ContactSet;

std::int64_t mono_ns() {
  timespec ts{};
  (void)clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000LL + ts.tv_nsec;
}

struct Args {
  double rate_hz{200.0};
  double seconds{10.0};
  int points{8};
  int domain{-1};  // -1: the default domain of the config
  bool json{false};
  bool publisher{false};
};

bool parse(int argc, char** argv, Args& a, std::string& err) {
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    const char* v = i + 1 < argc ? argv[i + 1] : nullptr;
    auto num = [&](double& out, double lo, double hi) {
      if (v == nullptr) {
        err = k + " needs a value";
        return false;
      }
      char* end = nullptr;
      out = std::strtod(v, &end);
      if (end == v || *end != '\0' || !(out >= lo && out <= hi)) {
        err = k + ": '" + v + "' is not a number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
        return false;
      }
      ++i;
      return true;
    };
    double d = 0.0;
    if (k == "--rate-hz") {
      if (!num(a.rate_hz, 1.0, 10000.0)) return false;
    } else if (k == "--seconds") {
      if (!num(a.seconds, 0.1, 3600.0)) return false;
    } else if (k == "--points") {
      if (!num(d, 0.0, cdli::haptics::kMaxContacts)) return false;
      a.points = static_cast<int>(d);
    } else if (k == "--domain") {
      if (!num(d, 0.0, 230.0)) return false;
      a.domain = static_cast<int>(d);
    } else if (k == "--json") {
      a.json = true;
    } else if (k == "--role" && v != nullptr && std::string(v) == "pub") {
      a.publisher = true;
      ++i;
    } else {
      err = "unknown argument '" + k + "'";
      return false;
    }
  }
  return true;
}

dds_domainid_t domain_of(const Args& a) {
  return a.domain < 0 ? DDS_DOMAIN_DEFAULT : static_cast<dds_domainid_t>(a.domain);
}

ContactSet sample_set(int points) {
  ContactSet s;
  s.foot = 0;
  s.object_id = 1;
  s.material.id = 1;
  s.count = points;
  for (int i = 0; i < points; ++i) {
    auto& p = s.points[static_cast<std::size_t>(i)];
    p.q_PF = cdli::haptics::Vec3(0.01 * i, 0.02, 0.0);
    p.n_PF = cdli::haptics::Vec3::UnitZ();
    p.t_PF = cdli::haptics::Vec3::UnitX();
    p.penetration_m = 0.001;
  }
  return s;
}

// The VEM side: the real publisher class, at the rate, for the duration plus a margin for matching.
int run_publisher(const Args& a) {
  ContactDds dds;
  std::string err;
  if (!dds.open(domain_of(a), true, false, err)) {
    std::fprintf(stderr, "cdli-dds-latency (pub): %s\n", err.c_str());
    return 1;
  }
  if (!dds.wait_matched(0, 5000)) {
    std::fprintf(stderr, "cdli-dds-latency (pub): no reader matched within 5 s\n");
    return 1;
  }
  ContactSet s = sample_set(a.points);
  cdli::haptics::WireStorage st{};
  cdli_haptics_msg_ContactSet w{};
  const auto period = std::chrono::nanoseconds(static_cast<std::int64_t>(1e9 / a.rate_hz));
  const auto n = static_cast<std::int64_t>(std::llround(a.seconds * a.rate_hz));
  auto next = std::chrono::steady_clock::now();
  for (std::int64_t k = 0; k < n; ++k) {
    next += period;
    std::this_thread::sleep_until(next);
    s.seq = static_cast<std::uint32_t>(k + 1);
    s.stamp_ns = mono_ns();
    cdli::haptics::to_wire(s, st, w);
    if (!dds.write(w)) {
      std::fprintf(stderr, "cdli-dds-latency (pub): write failed at sample %lld\n", static_cast<long long>(k));
      return 1;
    }
  }
  // Let the last samples go out before the participant is deleted.
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  return 0;
}

double pct(std::vector<double>& v, double p) {
  if (v.empty()) return NAN;
  const auto i = static_cast<std::size_t>(
      std::min<double>(static_cast<double>(v.size() - 1), std::floor(p * static_cast<double>(v.size() - 1))));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(i), v.end());
  return v[i];
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  std::string err;
  if (!parse(argc, argv, a, err)) {
    std::fprintf(stderr,
                 "cdli-dds-latency: %s\nusage: cdli-dds-latency [--rate-hz 200] [--seconds 10] [--points 8] "
                 "[--domain N] [--json]\n",
                 err.c_str());
    return 2;
  }
  if (a.publisher) return run_publisher(a);

  // The subscriber: a reader with the contact topic's QoS (best effort, keep last 4) and a waitset,
  // so the measured latency is the transport's, not a polling period's.
  const dds_entity_t pp = dds_create_participant(domain_of(a), nullptr, nullptr);
  if (pp < 0) {
    std::fprintf(stderr, "cdli-dds-latency: dds_create_participant: %s\n", dds_strretcode(pp));
    return 1;
  }
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 4);
  const dds_entity_t topic =
      dds_create_topic(pp, &cdli_haptics_msg_ContactSet_desc, cdli::haptics::kContactTopic[0], q, nullptr);
  // The publisher's partition (ContactDds: "cdli/<machine>", the default machine here).
  const char* parts[] = {"cdli/default"};
  dds_qos_t* sq = dds_create_qos();
  dds_qset_partition(sq, 1, parts);
  const dds_entity_t sub = dds_create_subscriber(pp, sq, nullptr);
  dds_delete_qos(sq);
  const dds_entity_t reader = topic > 0 && sub > 0 ? dds_create_reader(sub, topic, q, nullptr) : -1;
  dds_delete_qos(q);
  const dds_entity_t rc = reader > 0 ? dds_create_readcondition(reader, DDS_ANY_STATE) : reader;
  const dds_entity_t ws = rc > 0 ? dds_create_waitset(pp) : rc;
  if (ws < 0 || dds_waitset_attach(ws, rc, 0) != DDS_RETCODE_OK) {
    std::fprintf(stderr, "cdli-dds-latency: reader/waitset: %s\n", dds_strretcode(ws < 0 ? ws : -1));
    (void)dds_delete(pp);
    return 1;
  }

  // The peer: this program as the publisher.
  std::vector<std::string> pargs = {"/proc/self/exe",
                                    "--role",
                                    "pub",
                                    "--rate-hz",
                                    std::to_string(a.rate_hz),
                                    "--seconds",
                                    std::to_string(a.seconds),
                                    "--points",
                                    std::to_string(a.points)};
  if (a.domain >= 0) {
    pargs.emplace_back("--domain");
    pargs.emplace_back(std::to_string(a.domain));
  }
  std::vector<char*> pv;
  pv.reserve(pargs.size() + 1U);
  for (auto& s : pargs) pv.push_back(s.data());
  pv.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawn(&pid, "/proc/self/exe", nullptr, nullptr, pv.data(), environ) != 0) {
    std::fprintf(stderr, "cdli-dds-latency: cannot start the publisher: %s\n", std::strerror(errno));
    (void)dds_delete(pp);
    return 1;
  }

  const auto expected = static_cast<std::int64_t>(std::llround(a.seconds * a.rate_hz));
  std::vector<double> lat_us;
  lat_us.reserve(static_cast<std::size_t>(expected) + 16U);
  std::uint32_t last_seq = 0U, out_of_order = 0U;
  std::uint32_t bytes = 0U;
  const std::int64_t deadline = mono_ns() + static_cast<std::int64_t>((a.seconds + 8.0) * 1e9);
  void* buf[8] = {};
  dds_sample_info_t info[8];
  int status = -1;
  // Takes everything queued; returns the number of valid samples.
  auto drain = [&]() {
    int got_now = 0;
    for (;;) {
      const dds_return_t n = dds_take(reader, buf, info, 8, 8);
      if (n <= 0) break;
      const std::int64_t now = mono_ns();
      for (int i = 0; i < n; ++i) {
        if (!info[i].valid_data) continue;
        const auto* s = static_cast<const cdli_haptics_msg_ContactSet*>(buf[i]);
        lat_us.push_back(static_cast<double>(now - s->stamp_ns) * 1e-3);
        if (s->seq <= last_seq) ++out_of_order;
        last_seq = std::max(last_seq, s->seq);
        if (bytes == 0U) bytes = cdli::haptics::serialized_size(*s);
        ++got_now;
      }
      (void)dds_return_loan(reader, buf, n);
    }
    return got_now;
  };
  while (mono_ns() < deadline) {
    (void)dds_waitset_wait(ws, nullptr, 0, DDS_MSECS(100));
    (void)drain();
    int st = 0;
    if (status < 0 && waitpid(pid, &st, WNOHANG) == pid) {
      status = WIFEXITED(st) ? WEXITSTATUS(st) : 128;
      // What is still on its way, then stop.
      const std::int64_t grace = mono_ns() + 200'000'000LL;
      while (mono_ns() < grace) {
        if (dds_waitset_wait(ws, nullptr, 0, DDS_MSECS(50)) <= 0) break;
        (void)drain();
      }
      break;
    }
  }
  if (status < 0) {
    (void)kill(pid, SIGTERM);
    int st = 0;
    (void)waitpid(pid, &st, 0);
  }
  (void)dds_delete(pp);
  const auto got = static_cast<std::int64_t>(lat_us.size());
  std::uint64_t over_1ms = 0U;
  for (double l : lat_us) over_1ms += l > 1000.0 ? 1U : 0U;
  std::vector<double> v = lat_us;
  const double p50 = pct(v, 0.50), p99 = pct(v, 0.99), p999 = pct(v, 0.999);
  const double mx = v.empty() ? NAN : *std::max_element(v.begin(), v.end());
  if (a.json) {
    std::printf(
        "{\"rate_hz\": %.1f, \"seconds\": %.1f, \"points\": %d, \"bytes\": %u, \"sent\": %lld, \"received\": %lld, "
        "\"out_of_order\": %u, \"p50_us\": %.1f, \"p99_us\": %.1f, \"p999_us\": %.1f, \"max_us\": %.1f, "
        "\"over_1ms\": %llu}\n",
        a.rate_hz, a.seconds, a.points, bytes, static_cast<long long>(expected), static_cast<long long>(got),
        out_of_order, p50, p99, p999, mx, static_cast<unsigned long long>(over_1ms));
  } else {
    std::printf(
        "contact-set latency (%d points, %u B serialized, %.0f Hz, %.1f s): received %lld of %lld, one way p50 %.0f "
        "us, p99 %.0f us, p99.9 %.0f us, max %.0f us; over 1 ms: %llu (%.3f %%)\n",
        a.points, bytes, a.rate_hz, a.seconds, static_cast<long long>(got), static_cast<long long>(expected), p50, p99,
        p999, mx, static_cast<unsigned long long>(over_1ms),
        got > 0 ? 100.0 * static_cast<double>(over_1ms) / static_cast<double>(got) : 0.0);
  }
  if (status != 0) {
    std::fprintf(stderr, "cdli-dds-latency: the publisher ended with status %d\n", status);
    return 1;
  }
  if (static_cast<double>(got) < 0.9 * static_cast<double>(expected)) {
    std::fprintf(stderr, "cdli-dds-latency: only %lld of %lld samples arrived\n", static_cast<long long>(got),
                 static_cast<long long>(expected));
    return 1;
  }
  return 0;
}
