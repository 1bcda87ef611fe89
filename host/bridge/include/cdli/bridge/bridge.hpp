// SPDX-License-Identifier: Apache-2.0
#pragma once
// cdli-bridge: the live system's host. A 1 kHz real-time thread (absolute deadlines, SCHED_FIFO,
// mlockall and affinity when permitted) runs, in a fixed order every cycle, read -> compute ->
// write: commands from the operator queue, the newest contact sets, MachineController::step
// (which polls the four ReelLinks, runs both platforms and sends setpoints), then hands state
// to the DDS thread. A soft-real-time DDS thread owns every DDS call (dds_write allocates): it
// validates contact sets into the lock-free inboxes, verifies operator commands (HMAC, expiry,
// replay) before they reach the real-time thread, and publishes PlatformState, ReelStates,
// SafetyEvent, BridgeStats and the Geometry. The two threads share nothing but SPSC queues and
// the inboxes' triple buffers: no locks, no waits.
#include <array>
#include <atomic>
#include <cstdint>
#include <limits>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "can/can_backends.hpp"
#include "cdli/bridge/dds_waiter.hpp"
#include "cdli/bridge/recorder.hpp"
#include "cdli/bridge/reel_entry.hpp"
#include "cdli/control/machine_controller.hpp"
#include "cdli/control/reel_link.hpp"
#include "cdli/dds/authority.hpp"
#include "cdli/dds/node.hpp"
#include "cdli/haptics/contact_dds.hpp"
#include "cdli/mechanics/geometry.hpp"
#include "cdli/protocol/e2e.hpp"
#include "cdli/protocol/receive.hpp"
#include "cdli/rt/periodic.hpp"
#include "cdli/rt/spsc_queue.hpp"

namespace cdli::bridge {

// A VEM heartbeat repeats the last full sample with that sample's query stamp plus 1 ns per
// repeat (docs/vem.md; at most max_hold / heartbeat, 10, repeats): a stamp within
// kHeartbeatStampSpan_ns after the last full one is a heartbeat. True for a full sample, which
// becomes the last one.
inline constexpr std::int64_t kHeartbeatStampSpan_ns = 1000;
inline constexpr std::int64_t kNoFullSample = std::numeric_limits<std::int64_t>::min();
inline bool full_sample(std::int64_t stamp_ns, std::int64_t& last_full_ns) {
  if (last_full_ns != kNoFullSample && stamp_ns >= last_full_ns && stamp_ns - last_full_ns <= kHeartbeatStampSpan_ns) {
    return false;
  }
  last_full_ns = stamp_ns;
  return true;
}

struct BridgeOptions {
  std::string config_path;             // cdli.yaml
  std::array<std::string, 4> buses{};  // left 0, left 1, right 0, right 1 (CanPort specs)
  std::string machine{"default"};      // DDS partition cdli/<machine>
  std::uint32_t domain{0};             // DDS domain id
  std::string token_path;              // operator token (0600); empty: no arming over DDS
  rt::RtRequest rt{};                  // SCHED_FIFO, mlockall, CPU; each falls back
  control::MachineControllerConfig control{};
  // The reels' control rate: the controller's fastest loops are matched to their tension
  // bandwidth (control::match_reel_bandwidth). 1 kHz: cdli-reel on Linux; 5000 for the MCU boards.
  double reel_rate_Hz{1000.0};
  bool dds{true};          // false: no DDS thread (tests of the real-time side)
  std::uint16_t epoch{0};  // 0: drawn from the clock at start
  // 0: the DDS thread waits on a waitset (contact sets and commands taken on arrival); N > 0:
  // it sleeps N ms between polls, as before the waitset (kept to measure the difference).
  int dds_poll_ms{0};
  // The flight recorder's length in cycles (the last ones are kept); 0: off. Allocated by open().
  std::size_t recorder_cycles{0};
};

// Reels latched in TIMEOUT, FAULT or ESTOP, 4 bits per reel (platform * 8 + node): the ReelState
// value, 0 when not latched. The bridge refuses READY (and arming) while any is set.
using LatchedReels = std::uint64_t;
[[nodiscard]] inline std::uint8_t latched_state(LatchedReels l, int platform, int node) {
  return static_cast<std::uint8_t>((l >> (4U * static_cast<unsigned>(platform * 8 + node))) & 0xFU);
}
// Every reel's state from the newer of its status and its heartbeat, if that is at most
// `max_age_cycles` old; a reel not heard within that is not latched (the controller's self-test
// waits for it). links: left 0, left 1, right 0, right 1.
[[nodiscard]] LatchedReels latched_reels(const std::array<const control::ReelLink*, 4>& links,
                                         std::uint32_t max_age_cycles = 250U);
// "left reel 2 TIMEOUT, right reel 5 FAULT"; empty when none.
[[nodiscard]] std::string describe_latched(LatchedReels l);

// What the real-time thread does on the operator's behalf (already authorised).
// kClearFaults (only in SELF_TEST or READY): for 40 cycles disabled setpoints to the buses of
// the reels latched now (the firmware clears a TIMEOUT only while valid setpoints flow) and a
// ClearFaults to each still latched, at 10 and 20 cycles. The bridge never clears on its own.
enum class RtOp : std::uint8_t { kEStop, kStop, kArm, kActivate, kReset, kClearFaults };

// A hazard the real-time thread saw appear (for the event log and the tests).
// Or, with readmitted_reels set, the end of a silence within the ride-through (not a hazard: the
// reels were heard again, fault-free, and take their share of the wrench again).
struct HazardEvent {
  std::int64_t stamp_ns{0};
  std::uint8_t platform{0};
  std::uint16_t hazards{0};  // the bits that appeared this cycle
  std::uint8_t host_state{0};
  std::array<char, 96> text{};       // the controller's or the sequencer's reason, if any
  std::uint8_t readmitted_reels{0};  // bit = node; nonzero: a re-admission
  std::uint32_t silent_cycles{0};    // how long the re-admitted reels were silent
  std::uint64_t readmissions{0};     // the platform's re-admissions so far
};

// SafetyEvent.code of a re-admission (a bit above every hazard bit; severity warning, reel = its
// node or 255 when several came back together).
inline constexpr std::uint16_t kEventReelReadmitted = 0x8000U;
// "platform 0: reel 2 silent 9 cycles, heard again: re-admitted (1 so far)" (reels 2+5 when several).
[[nodiscard]] std::string describe_readmission(const HazardEvent& e);

class Bridge {
 public:
  Bridge() = default;
  Bridge(const Bridge&) = delete;
  Bridge& operator=(const Bridge&) = delete;
  ~Bridge();
  // Loads and checks the config, opens the buses and DDS, builds everything the cycle needs.
  // Empty string on success, else the reason naming what failed.
  [[nodiscard]] std::string open(const BridgeOptions& opt);
  // Starts the threads; returns at once.
  void start();
  // Stops both threads (the reels then time out into their safe state on their own).
  void stop();
  [[nodiscard]] bool running() const { return running_.load(); }

  // From any non-real-time thread: queue an operator action (false when the queue is full). The
  // callers serialise on a mutex of their own (the queue has one producer); the real-time thread
  // only pops, never locks. The DDS thread's verified commands have a queue of their own.
  bool request(RtOp op) {
    const std::lock_guard<std::mutex> lock(request_mu_);
    return ops_local_.push(op);
  }
  // Observation (any thread).
  [[nodiscard]] control::HostState state() const { return static_cast<control::HostState>(state_.load()); }
  bool take_hazard(HazardEvent& e) { return hazards_.pop(e); }
  [[nodiscard]] bool stats(rt::CycleSummary& s) const { return stats_ ? stats_->published(s) : false; }
  [[nodiscard]] const rt::RtReport& rt_report() const { return rt_report_; }
  [[nodiscard]] std::uint64_t cycles() const { return cycles_.load(); }
  // Why the last command was refused or why SELF_TEST has not passed (the controller's, or the
  // bridge's latched-reel check: latched_text() then names the reels).
  [[nodiscard]] const char* reason() const { return reason_.load(); }
  [[nodiscard]] LatchedReels latched() const { return latched_.load(std::memory_order_relaxed); }
  [[nodiscard]] std::string latched_text() const { return describe_latched(latched()); }
  // ClearFaults commands sent on the operator's behalf (kClearFaults), in total.
  [[nodiscard]] std::uint64_t clears_sent() const { return clears_sent_.load(std::memory_order_relaxed); }
  // Contact-set age when the 1 kHz thread takes it: its stamp (the VEM's CLOCK_MONOTONIC at
  // publication) to the take, so DDS transit + the DDS thread's wait + the hand-over.
  [[nodiscard]] bool contact_age(rt::LatencySummary& s) const { return contact_age_.published(s); }
  // Its part before the hand-over: the stamp to the DDS thread's offer into the inbox (what the
  // waitset shortens; published every 100 sets and at stop()).
  [[nodiscard]] bool contact_handover_age(rt::LatencySummary& s) const { return contact_handover_age_.published(s); }
  // The DDS thread's wake-ups by a sample (waitset mode; 0 in poll mode) and the wait's errors.
  [[nodiscard]] std::uint64_t dds_data_wakes() const { return waiter_ ? waiter_->data_wakes() : 0U; }
  [[nodiscard]] std::uint64_t dds_wait_errors() const { return waiter_ ? waiter_->errors() : 0U; }
  // Silent reels heard again within the ride-through and re-admitted, per platform
  // (control::SafetyConfig::reel_silent_stop_cycles; each such silence also raised kHazReelSilent).
  [[nodiscard]] std::uint64_t reel_silent_recoveries(int platform) const {
    return recoveries_[static_cast<std::size_t>(platform & 1)].load(std::memory_order_relaxed);
  }
  // The flight recorder (BridgeOptions::recorder_cycles), or null; read it after stop().
  [[nodiscard]] const CycleRecorder* recorder() const { return running_.load() ? nullptr : recorder_.get(); }

 private:
  void rt_loop();
  void dds_loop();
  void take_inputs();  // DDS thread: contact sets into the inboxes, operator commands verified
  void publish_outputs(std::uint32_t tick, std::uint32_t& event_seq);
  // Real-time thread: ClearFaults to each latched reel; nullptr, or why it was refused.
  const char* clear_latched(LatchedReels latched);
  void clear_step(LatchedReels latched);  // each cycle, after the controller's step
  // Parameter service (kParamGet/kParamSet/kParamSave): the DDS thread forwards each to the
  // reel's parameter service over CAN on ports of its own (one more socket per bus, opened on
  // demand and closed when idle, so that the real-time thread's ReelLinks never see these
  // frames), and replies when the reel answers.
  // False: `rep` holds the immediate refusal; true: the reply follows from param_poll().
  bool param_request(const cdli_msg_Command& c, cdli_msg_CommandReply& rep);
  void param_poll(std::int64_t now_ns);
  struct ParamPending {
    bool used{false};
    bool sent{false};  // false: waiting for the reel's epoch on a newly opened port
    std::uint64_t nonce{0};
    std::uint8_t bus{0};
    std::uint8_t node{0};
    std::uint8_t op{0};
    std::uint16_t id{0};
    float value{0.0F};
    std::int64_t deadline_ns{0};
  };

  BridgeOptions opt_{};
  mech::Machine machine_{};
  std::array<can::OpenResult, 4> ports_{};
  std::array<std::unique_ptr<control::ReelLink>, 4> links_{};
  std::unique_ptr<control::MachineController> ctl_;
  std::unique_ptr<rt::CycleStats> stats_;
  std::unique_ptr<CycleRecorder> recorder_;
  std::unique_ptr<haptics::ContactDds> contacts_dds_;
  std::unique_ptr<dds::Node> node_;
  // After contacts_dds_ and node_: destroyed first (its conditions are on their readers).
  std::unique_ptr<DdsWaiter> waiter_;
  std::array<dds_entity_t, 2> contact_readers_{};
  std::unique_ptr<dds::Verifier> verifier_;
  std::array<std::unique_ptr<haptics::ContactInbox>, 2> inbox_{};

  rt::SpscQueue<RtOp, 16> ops_{};        // DDS thread -> real-time thread
  rt::SpscQueue<RtOp, 16> ops_local_{};  // request() -> real-time thread
  std::mutex request_mu_;
  rt::SpscQueue<HazardEvent, 64> hazards_{};
  rt::SpscQueue<HazardEvent, 64> hazard_events_dds_{};
  rt::SpscQueue<cdli_msg_PlatformState, 16> pub_platform_{};
  // ReelStates travels with its 8 entries inline; the DDS thread binds the sequence to its copy.
  struct ReelSnapshot {
    cdli_msg_ReelStates head{};
    std::array<cdli_msg_ReelEntry, 8> entries{};
  };
  rt::SpscQueue<ReelSnapshot, 8> pub_reels_{};
  // The newest receive split of each bus (DDS thread only) and the links' TX failures.
  std::array<std::array<RxSplit, 2>, 2> bus_rx_{};
  std::atomic<std::uint32_t> tx_failed_{0};

  std::array<std::unique_ptr<can::CanPort>, 4> param_ports_{};
  std::array<std::int64_t, 4> param_last_use_ns_{};
  std::array<std::array<protocol::E2eStream, 8>, 4> param_hb_{};
  std::array<std::array<protocol::E2eStream, 8>, 4> param_resp_{};
  std::array<std::array<std::uint8_t, 8>, 4> param_seq_{};
  std::array<ParamPending, 8> param_pending_{};
  protocol::RxStats param_rx_{};
  std::uint16_t epoch_{0};

  rt::RtReport rt_report_{};
  std::atomic<bool> running_{false};
  std::atomic<bool> stop_{false};
  std::atomic<std::uint8_t> state_{0};
  std::atomic<std::uint64_t> cycles_{0};
  std::atomic<const char*> reason_{""};
  std::atomic<LatchedReels> latched_{0U};
  std::atomic<std::uint64_t> clears_sent_{0U};
  std::array<std::atomic<std::uint64_t>, 2> recoveries_{};
  std::uint32_t clear_countdown_{0U};  // real-time thread only
  // The contact-set ages count the VEM's full samples only: a heartbeat repeats the last full
  // sample with its query's stamp plus 1 ns per repeat (docs/vem.md), so its age is the hold (up
  // to the VEM's 100 ms), not the path's latency. The stamp of the last full sample per foot:
  std::array<std::int64_t, 2> full_stamp_take_ns_{kNoFullSample, kNoFullSample};      // real-time thread
  std::array<std::int64_t, 2> full_stamp_handover_ns_{kNoFullSample, kNoFullSample};  // DDS thread
  rt::LatencyStats contact_age_{};
  rt::LatencyStats contact_handover_age_{};    // DDS thread
  std::array<std::uint64_t, 2> inbox_seen_{};  // DDS thread: accepted() at the last look
  LatchedReels event_latched_{0U};             // DDS thread: the last SafetyEvent's latched set
  std::thread rt_thread_;
  std::thread dds_thread_;
};

}  // namespace cdli::bridge
