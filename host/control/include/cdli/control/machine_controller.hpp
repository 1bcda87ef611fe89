// SPDX-License-Identifier: Apache-2.0
#pragma once
// Both platforms, the washout (and the world_from_lab transform the VEM needs), the host state
// machine BOOT -> SELF_TEST -> READY -> ARMED -> ACTIVE, SAFE_STOP, ESTOP, and the host's
// safety reactions, on four ReelLinks (the shipped 2 buses per platform). One step() per 1 kHz
// cycle: poll every link, fill both PlatformInputs, run both PlatformControllers and the
// washout, detect hazards, advance the state machine and the per-platform controlled stop,
// send heartbeats, setpoints and commands. Allocation-free after construction. The reaction
// table (hazard, detection, reaction, time bound) is in docs/control.md.
//
// States (HostHeartbeat.state):
//   BOOT      before the first step;
//   SELF_TEST every reel's heartbeat and status with the expected firmware version, fresh and
//             plausible F/T and IMU (if required), the home pose wrench-feasible; the first
//             failure is kept as the reason and refuses arming (stays in SELF_TEST until it
//             passes);
//   READY     all 16 reels IDLE (or latched: arm() clears them first);
//   ARMED     arm(): clear faults, arm, pretension, homing at the home pose; every reel in
//             PRETENSION and homed; setpoints flow in mode hold-minimum;
//   ACTIVE    activate(): track-mode setpoints from the OTD; every reel ACTIVE;
//   SAFE_STOP a hazard (or stop()) on a platform: that platform's controlled stop (hold the pose
//             in admittance, ramp the setpoints to tau_min, disarm); the other platform keeps
//             its control and the washout decelerates to rest; leaves by reset() once stopped;
//   ESTOP     estop(): the EStop broadcast at 20 Hz on every bus, setpoints disabled; reset().
// A silent VEM is the haptics' reaction (freeze, hold the loaded DOFs, one event, washout to
// rest): reported as a hazard, it does not disarm.
#include <array>
#include <cstdint>

#include "cdli/control/platform_controller.hpp"
#include "cdli/control/reel_link.hpp"
#include "cdli/control/sequencer.hpp"
#include "cdli/haptics/washout.hpp"

namespace cdli::control {

// Hazards of one platform (bits of PlatformReport::hazards).
enum Hazard : std::uint16_t {
  kHazReelFault = 1U << 0U,   // a reel in TIMEOUT/FAULT/ESTOP, or reporting fault bits, while armed
  kHazReelSilent = 1U << 1U,  // a reel's status older than reel_stale_cycles while armed
  kHazDkp = 1U << 2U,         // the pose held for dkp_fail_cycles in a row
  kHazOtd = 1U << 3U,         // no fresh tension solution for otd_infeasible_cycles in a row
  kHazVemSilent = 1U << 4U,   // the VEM watchdog froze the contacts (not a disarm)
  kHazWrench = 1U << 5U,      // the measured wrench beyond the limits for wrench_cycles
  kHazWorkspace = 1U << 6U,   // outside the workspace box or tilt limit
  kHazSensor = 1U << 7U,      // F/T or IMU silent or rejected for sensor_stale_cycles
  kHazOperator = 1U << 8U,    // stop() or estop()
  kHazSequence = 1U << 9U,    // the boot-to-active sequence failed
};

enum class StopPhase : std::uint8_t { kNone = 0, kHold, kRamp, kDisarm, kStopped };
[[nodiscard]] const char* to_string(StopPhase p) noexcept;

struct SafetyConfig {
  std::uint32_t reel_stale_cycles{3};  // the cycle uses a status at most this old
  std::uint32_t dkp_fail_cycles{5};
  std::uint32_t otd_infeasible_cycles{20};
  std::uint32_t wrench_cycles{3};
  std::uint32_t sensor_stale_cycles{20};
  double hold_s{0.3};           // admittance hold before the ramp
  double ramp_N_per_s{2000.0};  // the firmware's own safe ramp (safe.ramp)
  // true: ramp the setpoints to tau_min after the hold, then brake. With a person standing on the
  // plate that lowers the floor under the foot: a stop during the SIL walk latched 13 reels 50 ms
  // into the ramp, braking at the held pose none (SilLoop.AControlledStopDuringTheWalk...).
  bool ramp_to_pretension{false};
  std::uint32_t disarm_cycles{50};        // bound on the disarm phase
  std::uint32_t estop_repeat_cycles{50};  // 20 Hz
  bool redistribute_lost_reel{true};      // a faulted reel's cable goes to the OTD as tau_min
  // A reel silent while tracking (kHazReelSilent: no status for reel_stale_cycles) is raised and
  // its cable redistributed at once; the platform stops only if a reel stays silent this many
  // cycles, or comes back latched or faulted (kHazReelFault). A reel heard again within it,
  // without a fault, is re-admitted (PlatformReport::reel_silent_recoveries): a few lost status
  // frames (a bus glitch, a preempted board process) are not a lost reel. 0: stop at detection.
  std::uint32_t reel_silent_stop_cycles{20};
};

// A sensor sample's instant on the sensor's own clock: its sequence counter times its period. The
// host's cycle times cannot stand in for it: they jitter by a fraction of a period (a late wake
// and the catch-up after it), and a sample repeated across cycles must keep exactly its time, or
// a derivative over two "different" times of one sample divides a rounding error by ~1e-11 s
// (the live run's 1e7 rad/s^2 spikes through the IMU's omega_dot, docs/live.md). Only differences
// of these times are meaningful.
class SampleClock {
 public:
  explicit SampleClock(double period_s = 1e-3) : period_s_(period_s) {}
  // Each cycle. age: cycles since the newest sample was received (0: this cycle; kNeverSeen: never);
  // seq: its sequence counter; now_s: the cycle's time. Returns the newest sample's instant.
  double update(std::uint32_t age, std::uint8_t seq, double now_s);
  void reset() { have_ = false; }

 private:
  double period_s_;
  double t_s_{0.0};
  std::uint8_t seq_{0};
  std::uint32_t silent_{0};  // cycles since the last received sample
  bool have_{false};
};

struct MachineControllerConfig {
  PlatformControllerConfig platform{};
  haptics::WashoutConfig washout{};
  SequencerConfig sequencer{};
  SafetyConfig safety{};
  std::uint32_t sensor_fresh_cycles{3};
  double imu_period_s{1e-3};   // the IMU's sample period (REFERENCE-MACHINE: 1 kHz): its samples' spacing
  bool require_sensors{true};  // SELF_TEST needs the F/T and IMU nodes
  bool interference{false};    // pair interference flags cables (see docs/control.md)
};

struct PlatformReport {
  StopPhase stop{StopPhase::kNone};
  std::uint16_t hazards{0};      // latched since the last reset()
  std::uint16_t hazards_now{0};  // detected this cycle
  double first_hazard_s{-1.0};   // now_s of the first detection (-1: none)
  protocol::SetpointMode mode{protocol::SetpointMode::kDisabled};
  bool setpoints_sent{false};
  Tensions setpoints_N{Tensions::Zero()};  // what went out this cycle
  std::uint8_t equality_cables{0};
  std::uint32_t silent_run{0};               // consecutive cycles with a reel silent
  std::uint64_t reel_silent_recoveries{0};   // silences that ended within the ride-through
  std::uint8_t silent_reels{0};              // the reels silent in the current run (bit = node)
  std::uint8_t readmitted_reels{0};          // the last re-admission's reels (bit = node)
  std::uint32_t readmitted_after_cycles{0};  // how long that silence lasted, in cycles
};

struct MachineOutputs {
  HostState state{HostState::kBoot};
  std::uint64_t cycle{0};
  std::array<PlatformReport, 2> platform{};
  haptics::WashoutOutput washout{};
  bool vem_event{false};  // a VEM watchdog raised its SafetyEvent this cycle
};

class MachineController {
 public:
  // links: {left bus 0, left bus 1, right bus 0, right bus 1}; they outlive the controller.
  MachineController(const mech::Machine& machine, std::array<ReelLink*, 4> links,
                    const MachineControllerConfig& cfg = {});

  // One cycle. sets[k]: the contact set handed over this cycle for foot k, or null. now_s is
  // monotonic (the contact sets' clock), dt_s the measured period.
  const MachineOutputs& step(double now_s, double dt_s, const std::array<const haptics::ContactSet*, 2>& sets);

  // Operator commands; false (and reason()) when refused in the current state.
  bool arm();       // READY -> ARMED
  bool activate();  // ARMED -> ACTIVE
  void stop();      // a controlled stop of both platforms
  void estop();     // ESTOP from anywhere
  bool reset();     // SAFE_STOP once both are stopped, or ESTOP -> SELF_TEST (reels cleared by arm())

  [[nodiscard]] HostState state() const { return out_.state; }
  [[nodiscard]] const MachineOutputs& output() const { return out_; }
  [[nodiscard]] const PlatformController& platform(int k) const { return pc_[static_cast<std::size_t>(k)]; }
  PlatformController& platform(int k) { return pc_[static_cast<std::size_t>(k)]; }
  [[nodiscard]] const PlatformInputs& inputs(int k) const { return in_[static_cast<std::size_t>(k)]; }
  [[nodiscard]] const Sequencer& sequencer(int k) const { return seq_[static_cast<std::size_t>(k)]; }
  [[nodiscard]] const haptics::Washout& washout() const { return washout_; }
  [[nodiscard]] const Eigen::Isometry3d& world_from_lab() const { return washout_.world_from_lab(); }
  // Why the last command was refused, or why SELF_TEST has not passed (static strings).
  [[nodiscard]] const char* reason() const { return reason_; }
  [[nodiscard]] const MachineControllerConfig& config() const { return cfg_; }

 private:
  void fill_inputs(int k, double now_s, double dt_s, const haptics::ContactSet* set);
  [[nodiscard]] std::uint16_t detect(int k);
  void begin_stop(int k, std::uint16_t hazards, double now_s);
  void run_stop(int k, double dt_s);
  void send(int k);
  [[nodiscard]] bool self_test_passed();
  void set_state(HostState s) { out_.state = s; }

  mech::Machine machine_;
  MachineControllerConfig cfg_;
  std::array<ReelLink*, 4> links_;
  std::array<PlatformController, 2> pc_;
  std::array<Sequencer, 2> seq_;
  std::array<PlatformInputs, 2> in_{};
  std::array<SampleClock, 2> imu_clock_;
  std::array<std::uint32_t, 2> wrench_run_{};
  std::array<std::uint32_t, 2> sensor_run_{};
  std::array<double, 2> stop_t_s_{};
  std::array<std::uint32_t, 2> stop_cycles_{};
  std::array<Tensions, 2> stop_tau_N_{};
  std::array<bool, 2> tracking_{};
  std::array<bool, 2> homed_{};
  std::array<bool, 2> home_ok_{};
  std::array<SeqRequest, 2> seq_req_{};
  haptics::Washout washout_;
  MachineOutputs out_{};
  const char* reason_{""};
  double now_s_{0.0};
  std::uint32_t estop_countdown_{0};
  std::uint16_t cycle16_{0};
};

}  // namespace cdli::control
