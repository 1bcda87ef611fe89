// SPDX-License-Identifier: Apache-2.0
// An independent observer of the machine for the dashboard's browser test: it listens on the
// four CAN buses and prints, as JSON lines on stdout, every change of a reel's reported state
// (from its own ReelStatus frames, E2E-checked), every change of its heartbeat's watchdog
// counters (host timeouts, rx errors), and the first e-stop broadcast of each sender
// on each bus, stamped with CLOCK_REALTIME in ms (the browser's Date.now() clock).
//   dash-can-observer BUS_L0 BUS_L1 BUS_R0 BUS_R1
#include <sched.h>

#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <ctime>
#include <thread>

#include "can/can_backends.hpp"
#include "cdli/protocol/e2e.hpp"
#include "cdli/protocol/protocol.hpp"
#include "cdli/protocol/receive.hpp"

namespace {
volatile std::sig_atomic_t g_stop = 0;
void on_stop(int) {
  g_stop = 1;
}
double realtime_ms() {
  timespec ts{};
  (void)clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}
}  // namespace

int main(int argc, char** argv) {
  using namespace cdli;
  if (argc != 5) {
    std::fprintf(stderr, "usage: dash-can-observer BUS_L0 BUS_L1 BUS_R0 BUS_R1\n");
    return 2;
  }
  std::array<std::unique_ptr<can::CanPort>, 4> ports;
  for (std::size_t b = 0; b < 4; ++b) {
    can::OpenResult r = can::open_port(argv[b + 1]);
    if (!r.port) {
      std::fprintf(stderr, "dash-can-observer: %s: %s\n", argv[b + 1], r.error.c_str());
      return 1;
    }
    ports[b] = std::move(r.port);
  }
  (void)std::signal(SIGTERM, on_stop);
  (void)std::signal(SIGINT, on_stop);
  // Its timestamps are the measurement: below the reels (50), above everything else.
  sched_param sp{};
  sp.sched_priority = 40;
  (void)sched_setscheduler(0, SCHED_FIFO, &sp);
  struct Reel {
    protocol::E2eStream hb{};
    protocol::E2eStream st{};
    int state{-1};
    std::uint16_t faults{0};
    bool have_counters{false};
    std::uint16_t host_timeouts{0};
    std::uint16_t rx_errors{0};
  };
  std::array<std::array<Reel, 8>, 2> reels{};
  std::array<std::array<protocol::E2eStream, 4>, 4> estop_stream{};
  std::array<std::array<bool, 4>, 4> estop_seen{};
  protocol::RxStats rx;
  std::printf("{\"ready\":true}\n");
  std::fflush(stdout);
  const pid_t parent = getppid();
  // A test runner killed on its timeout leaves no helper behind: exit with the parent.
  while (g_stop == 0 && getppid() == parent) {
    bool any = false;
    for (std::size_t b = 0; b < 4; ++b) {
      const std::size_t p = b / 2U;
      can::Frame f;
      for (int k = 0; k < 256 && ports[b]->receive(f) == can::PortStatus::kOk; ++k) {
        any = true;
        std::uint8_t node = 0;
        if (f.id >= 0x600U && f.id < 0x608U) {
          Reel& r = reels[p][f.id - 0x600U];
          protocol::NodeHeartbeat hb{};
          if (protocol::receive(f, r.hb, rx, hb, node)) {
            (void)r.st.announce_epoch(hb.epoch);
            // The reel's own watchdog counters, reported when they change (and at the first).
            if (!r.have_counters || hb.host_timeouts != r.host_timeouts || hb.rx_errors != r.rx_errors) {
              r.have_counters = true;
              r.host_timeouts = hb.host_timeouts;
              r.rx_errors = hb.rx_errors;
              std::printf(
                  "{\"t_ms\":%.3f,\"platform\":%zu,\"node\":%u,\"host_timeouts\":%u,\"period_misses\":%u,"
                  "\"rx_errors\":%u,\"reset_cause\":%u}\n",
                  realtime_ms(), p, f.id - 0x600U, hb.host_timeouts, hb.period_misses, hb.rx_errors, hb.reset_cause);
              std::fflush(stdout);
            }
          }
        } else if (f.id >= 0x100U && f.id < 0x108U) {
          Reel& r = reels[p][f.id - 0x100U];
          protocol::ReelStatus st{};
          if (r.st.epoch_known() && protocol::receive(f, r.st, rx, st, node) &&
              (st.state != r.state || st.faults != r.faults)) {
            r.state = st.state;
            r.faults = st.faults;
            std::printf("{\"t_ms\":%.3f,\"platform\":%zu,\"node\":%u,\"state\":%u,\"faults\":%u}\n", realtime_ms(), p,
                        f.id - 0x100U, st.state, st.faults);
            std::fflush(stdout);
          }
        } else if (f.id == 0x000U) {
          protocol::EStop e{};
          const std::uint8_t sender = protocol::peek_sender(protocol::spec(protocol::MsgId::EStop), f);
          if (sender >= 4U) continue;
          if (protocol::receive(f, estop_stream[b][sender], rx, e, node) && !estop_seen[b][e.sender]) {
            estop_seen[b][e.sender] = true;
            std::printf("{\"t_ms\":%.3f,\"estop_sender\":%u,\"bus\":%zu}\n", realtime_ms(), e.sender, b);
            std::fflush(stdout);
          }
        }
      }
    }
    // Always yield: at SCHED_FIFO a busy poll of 16 kHz of status frames would starve the
    // browser and the dashboard. The stamps are good to this period.
    (void)any;
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  return 0;
}
