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
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

#include "can/can_backends.hpp"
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

struct BridgeOptions {
  std::string config_path;             // cdli.yaml
  std::array<std::string, 4> buses{};  // left 0, left 1, right 0, right 1 (CanPort specs)
  std::string machine{"default"};      // DDS partition cdli/<machine>
  std::uint32_t domain{0};             // DDS domain id
  std::string token_path;              // operator token (0600); empty: no arming over DDS
  rt::RtRequest rt{};                  // SCHED_FIFO, mlockall, CPU; each falls back
  control::MachineControllerConfig control{};
  bool dds{true};          // false: no DDS thread (tests of the real-time side)
  std::uint16_t epoch{0};  // 0: drawn from the clock at start
};

// What the real-time thread does on the operator's behalf (already authorised).
enum class RtOp : std::uint8_t { kEStop, kStop, kArm, kActivate, kReset };

// A hazard the real-time thread saw appear (for the event log and the tests).
struct HazardEvent {
  std::int64_t stamp_ns{0};
  std::uint8_t platform{0};
  std::uint16_t hazards{0};  // the bits that appeared this cycle
  std::uint8_t host_state{0};
  std::array<char, 96> text{};  // the controller's or the sequencer's reason, if any
};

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

  // From any non-real-time thread: queue an operator action (false when the queue is full).
  bool request(RtOp op) { return ops_.push(op); }
  // Observation (any thread).
  [[nodiscard]] control::HostState state() const { return static_cast<control::HostState>(state_.load()); }
  bool take_hazard(HazardEvent& e) { return hazards_.pop(e); }
  [[nodiscard]] bool stats(rt::CycleSummary& s) const { return stats_ ? stats_->published(s) : false; }
  [[nodiscard]] const rt::RtReport& rt_report() const { return rt_report_; }
  [[nodiscard]] std::uint64_t cycles() const { return cycles_.load(); }
  // Why the last command was refused or why SELF_TEST has not passed (the controller's).
  [[nodiscard]] const char* reason() const { return reason_.load(); }

 private:
  void rt_loop();
  void dds_loop();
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
  std::unique_ptr<haptics::ContactDds> contacts_dds_;
  std::unique_ptr<dds::Node> node_;
  std::unique_ptr<dds::Verifier> verifier_;
  std::array<std::unique_ptr<haptics::ContactInbox>, 2> inbox_{};

  rt::SpscQueue<RtOp, 16> ops_{};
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
  std::thread rt_thread_;
  std::thread dds_thread_;
};

}  // namespace cdli::bridge
