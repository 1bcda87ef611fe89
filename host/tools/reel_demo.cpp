// SPDX-License-Identifier: Apache-2.0
// cdli-reel-demo: plays the bridge for the reels of one bus: announces itself, configures each
// reel over CAN, arms and homes them, streams a tension profile at 1 kHz, then goes silent and
// watches every reel reach its safe state on its own. Prints a table and draws a PNG.
//   cdli-reel-demo --bus udp:239.255.0.1:47000 --nodes 0,1,2,3 [--seconds 3] [--png FILE]
#include <time.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include "can/can_backends.hpp"
#include "cdli/protocol/protocol.hpp"
#include "cdli/protocol/receive.hpp"
#include "plot.hpp"

namespace {

using namespace cdli;
using namespace cdli::protocol;

constexpr std::uint16_t kBridgeEpoch = 0xB1D6U;
constexpr std::uint16_t kCliEpoch = 0xC11EU;

double now_s() {
  timespec ts{};
  (void)clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

struct Reel {
  std::uint8_t node{0U};
  E2eStream hb{};
  E2eStream status_stream{};
  E2eStream resp_stream{};
  ReelStatus status{};
  bool seen{false};
  std::uint32_t fw{0U};
  double sq_err{0.0};
  std::uint32_t n_err{0U};
  double max_err{0.0};
  double safe_after_s{-1.0};
  std::vector<double> t, measured, setpoint;
};

// The profile a cable sees while a foot loads and unloads its platform (1 Hz gait rhythm).
float profile_N(double t) {
  const double phase = std::fmod(t, 1.0);
  const double load = (phase < 0.6) ? std::sin(3.14159265358979 * phase / 0.6) : 0.0;
  return static_cast<float>(120.0 + 480.0 * load * load);
}

}  // namespace

int main(int argc, char** argv) {
  std::string bus = "udp:239.255.0.1:47000";
  std::string png;
  std::vector<std::uint8_t> nodes = {0U, 1U, 2U, 3U};
  double seconds = 3.0;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string_view a(argv[i]);
    if (a == "--bus") {
      bus = argv[i + 1];
    } else if (a == "--png") {
      png = argv[i + 1];
    } else if (a == "--seconds") {
      seconds = std::atof(argv[i + 1]);
    } else if (a == "--nodes") {
      nodes.clear();
      for (const char* p = argv[i + 1]; *p != '\0';) {
        char* end = nullptr;
        const long n = std::strtol(p, &end, 10);
        if (end == p || n < 0 || n > 7) {
          std::fprintf(stderr, "cdli-reel-demo: --nodes takes a list like 0,1,2,3 (0..7)\n");
          return 2;
        }
        nodes.push_back(static_cast<std::uint8_t>(n));
        p = (*end == ',') ? end + 1 : end;
      }
    } else {
      std::fprintf(stderr, "usage: cdli-reel-demo --bus PORT --nodes 0,1,2,3 [--seconds S] [--png FILE]\n");
      return 2;
    }
  }
  auto opened = can::open_port(bus);
  if (!opened.port) {
    std::fprintf(stderr, "cdli-reel-demo: %s\n", opened.error.c_str());
    return 1;
  }
  can::CanPort& port = *opened.port;
  std::vector<Reel> reels(nodes.size());
  for (std::size_t i = 0; i < nodes.size(); ++i) reels[i].node = nodes[i];
  RxStats stats{};
  std::uint8_t seq_hb = 0U, seq_cmd = 0U, seq_param = 0U, seq_sp = 0U;
  auto send = [&](const auto& m, std::uint8_t node, std::uint16_t epoch) {
    can::Frame f;
    if (encode(m, node, epoch, f).ok()) (void)port.send(f);
  };
  auto heartbeats = [&]() {
    HostHeartbeat hb{};
    hb.state = 4U;
    hb.epoch = kBridgeEpoch;
    hb.seq = seq_hb;
    send(hb, 0U, 0U);
    hb.epoch = kCliEpoch;
    send(hb, static_cast<std::uint8_t>(Sender::kCli), 0U);
    ++seq_hb;
  };
  auto command = [&](std::uint8_t node, Command c, std::int32_t arg) {
    ReelCommand m{};
    m.sender = static_cast<std::uint8_t>(Sender::kCli);
    m.command = static_cast<std::uint8_t>(c);
    m.arg = arg;
    m.seq = seq_cmd;
    send(m, node, kCliEpoch);
  };
  auto param = [&](std::uint8_t node, ParamOp op, std::uint16_t id, float v) {
    ParamRequest m{};
    m.sender = static_cast<std::uint8_t>(Sender::kCli);
    m.op = static_cast<std::uint8_t>(op);
    m.param_id = id;
    m.value = v;
    m.seq = seq_param;
    send(m, node, kCliEpoch);
  };
  auto setpoints = [&](float t_N, SetpointMode mode) {
    TensionSetpoints m{};
    m.mode = static_cast<std::uint8_t>(mode);
    std::uint8_t mask = 0U;
    for (const auto& r : reels) mask = static_cast<std::uint8_t>(mask | (1U << r.node));
    m.reel_mask = mask;
    m.tension_N.fill(t_N);
    m.seq = seq_sp++;
    send(m, 0U, kBridgeEpoch);
  };
  auto poll = [&]() {
    can::Frame f;
    for (int k = 0; k < 512 && port.receive(f) == can::PortStatus::kOk; ++k) {
      const Classified c = classify(f.id);
      if (c.spec == nullptr) continue;
      for (auto& r : reels) {
        if (r.node != c.node) continue;
        std::uint8_t n = 0U;
        if (c.id == MsgId::NodeHeartbeat) {
          NodeHeartbeat hb{};
          if (receive(f, r.hb, stats, hb, n)) {
            (void)r.status_stream.announce_epoch(hb.epoch);
            (void)r.resp_stream.announce_epoch(hb.epoch);
            r.seen = true;
            r.fw = hb.fw_version;
          }
        } else if (c.id == MsgId::ReelStatus) {
          (void)receive(f, r.status_stream, stats, r.status, n);
        } else if (c.id == MsgId::ParamResponse) {
          ParamResponse resp{};
          (void)receive(f, r.resp_stream, stats, resp, n);
        }
      }
    }
  };

  // The script, in host time; the loop runs at 1 kHz on an absolute clock.
  const double t_arm = 0.5, t_home = 0.8, t_track = 1.0, t_silent = t_track + seconds, t_end = t_silent + 0.5;
  bool done[5] = {};
  const double t0 = now_s();
  timespec next{};
  (void)clock_gettime(CLOCK_MONOTONIC, &next);
  for (;;) {
    next.tv_nsec += 1000000;
    if (next.tv_nsec >= 1000000000) {
      next.tv_nsec -= 1000000000;
      ++next.tv_sec;
    }
    (void)clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
    const double t = now_s() - t0;
    if (t > t_end) break;
    poll();
    if (t < t_silent && static_cast<int>(t * 1000.0) % 100 == 0) heartbeats();
    if (!done[0] && t > 0.1) {  // a timeout that suits a non-real-time kernel, saved
      for (const auto& r : reels) param(r.node, ParamOp::kSet, 30U, 0.020F);
      ++seq_param;
      for (const auto& r : reels) param(r.node, ParamOp::kSave, 0U, 0.0F);
      ++seq_param;
      done[0] = true;
    }
    if (!done[1] && t > 0.3) {
      for (const auto& r : reels) command(r.node, Command::kClearFaults, 0);
      ++seq_cmd;
      done[1] = true;
    }
    if (!done[2] && t > t_arm) {
      for (const auto& r : reels) command(r.node, Command::kArm, 0);
      ++seq_cmd;
      done[2] = true;
    }
    if (!done[3] && t > t_home) {
      for (const auto& r : reels) command(r.node, Command::kSetLengthOffset, 1500000);  // 1.5 m
      ++seq_cmd;
      done[3] = true;
    }
    if (t > t_arm && t < t_track) setpoints(30.0F, SetpointMode::kHoldMinimum);
    if (t >= t_track && t < t_silent) {
      const float sp = profile_N(t - t_track);
      setpoints(sp, SetpointMode::kTrack);
      for (auto& r : reels) {
        r.t.push_back(t - t_track);
        r.measured.push_back(r.status.tension_N);
        r.setpoint.push_back(sp);
        if (t > t_track + 0.3 && r.status.state == static_cast<std::uint8_t>(ReelState::kActive)) {
          const double e =
              static_cast<double>(r.status.tension_N) - static_cast<double>(profile_N(t - t_track - 0.002));
          r.sq_err += e * e;
          ++r.n_err;
          r.max_err = std::max(r.max_err, std::fabs(e));
        }
      }
    }
    if (t >= t_silent) {
      for (auto& r : reels) {
        if (r.safe_after_s < 0.0 && r.status.state == static_cast<std::uint8_t>(ReelState::kTimeout)) {
          r.safe_after_s = t - t_silent;
        }
      }
    }
  }

  std::printf("%-5s %-8s %-10s %-12s %-12s %-14s %s\n", "node", "fw", "tracked", "rms_err_N", "max_err_N",
              "safe_after_ms", "final state");
  bool ok = true;
  for (const auto& r : reels) {
    const double rms = (r.n_err > 0U) ? std::sqrt(r.sq_err / r.n_err) : -1.0;
    std::printf("%-5u 0x%06X %-10u %-12.1f %-12.1f %-14.1f %u (faults 0x%04X)\n", r.node, r.fw, r.n_err, rms, r.max_err,
                r.safe_after_s * 1e3, r.status.state, r.status.faults);
    ok = ok && r.seen && (r.n_err > 1000U) && (r.safe_after_s >= 0.0);
  }
  std::printf("rx rejected %u, crc errors %u, lost sequence numbers counted by the streams\n", stats.rejected(),
              stats.bad_crc);
  if (!png.empty() && !reels.empty()) {
    util::Plot p;
    p.title = "Reel tension tracking over the UDP CAN bus (cdli-reel, built-in plant, 1 kHz)";
    p.xlabel = "time [s]";
    p.ylabel = "tension [N]";
    util::Series sp;
    sp.title = "setpoint";
    sp.x = reels[0].t;
    sp.y = reels[0].setpoint;
    p.series.push_back(sp);
    for (const auto& r : reels) {
      util::Series m;
      m.title = "reel " + std::to_string(r.node) + " measured";
      m.x = r.t;
      m.y = r.measured;
      p.series.push_back(m);
    }
    const std::string err = util::render_png(p, png);
    if (!err.empty()) {
      std::fprintf(stderr, "cdli-reel-demo: %s\n", err.c_str());
    } else {
      std::printf("wrote %s\n", png.c_str());
    }
  }
  return ok ? 0 : 1;
}
