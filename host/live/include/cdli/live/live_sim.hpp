// SPDX-License-Identifier: Apache-2.0
#pragma once
// The plant and the walker of the live system (cdli-sim), behind the 16 cdli-reel processes'
// shared-memory HIL slots (boards/linux/reel/hil_slot.hpp) and, as the F/T and IMU nodes of each
// platform, on its CAN buses. One tick() is tick_us (200 us) of real time:
//   1. the run-time commands handed over by the soft side (faults, e-stop) are applied, timed
//      faults end;
//   2. plant substeps (2 of 100 us by default): on each simulated millisecond the walker steps
//      (once the host is ACTIVE, walk_from_s later) from the plant's truth; each substep reads every slot's actuators
//      (a reel whose tick has not advanced for stale_reel_ms is a dead board: no current, brake engaged, as the driver
//      and the spring brake do when the MCU stops), applies the foot wrench and the homing fixture, steps the plant,
//      writes every slot's sensors;
//   3. on each simulated millisecond the F/T and IMU samples go out on the buses through the
//      SIL's SensorNode codecs (1 kHz, as the real sensor nodes).
// The pieces are the lockstep SIL's (sim::MachinePlant, sim::Walker, sil::SensorNode,
// sil::FaultSpec); what differs is the time base (the wall clock) and the boundary (processes).
// tick() allocates nothing, takes no lock and never blocks (UDP/SocketCAN sends are
// non-blocking); everything is built in create().
#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "cdli/sil/faults.hpp"
#include "cdli/sil/sil.hpp"

namespace cdli::live {

enum class FixtureMode : std::uint8_t {
  kHold = 0U,        // the homing fixture never releases (the fault tests: platforms held at home)
  kReleaseOnActive,  // released over 20 ms once the host reports the platform ACTIVE (the SIL's rule)
};

struct LiveSimConfig {
  std::string machine_file;  // empty: the shipped host/config/cdli.yaml
  std::string hil_instance{"0"};
  std::array<std::string, 4> buses;  // left 0, left 1, right 0, right 1 (CanPort specs)
  std::string scene_file;            // empty: no walker terrain (flat ground at the home height)
  sil::GaitKind gait{sil::GaitKind::kNone};
  std::string gait_file;
  double gait_speed_m_s{1.2};
  double gait_cadence_steps_min{105.0};
  double body_mass_kg{67.0};
  double walk_from_s{0.5};
  FixtureMode fixture{FixtureMode::kReleaseOnActive};
  double plant_step_s{1.0e-4};
  // The real-time tick: the plant runs tick_us of simulated time per wake-up. Shorter than the
  // reels' 1 ms period on purpose: the HIL sample a reel reads is then at most one tick old (a
  // 1 ms tick added up to a whole period of delay to the reels' 1 kHz tension loops).
  long tick_us{200};
  double stale_reel_ms{5.0};
  // Synchronous boards (hil_slot.hpp): every sync_period_us of simulated time the plant's sample
  // triggers the boards' control period, and the plant waits up to sync_wait_us of wall time for
  // their commands. 0: the boards run on their own clocks.
  long sync_period_us{0};
  long sync_wait_us{400};
  // The flight recorder: the last recorder_ms milliseconds of plant (one row per simulated ms,
  // preallocated), written by write_recorder() at exit. 0: off.
  int recorder_ms{0};
  // It stops this many ms after the first row with a host in SAFE_STOP or ESTOP, so that the file
  // holds what led to the first stop, not the quiet end of the run. < 0: it never stops.
  int recorder_after_stop_ms{2000};
  std::uint64_t seed{1U};
  bool sensor_noise{true};
};

// A run-time command (the soft side parses, tick() applies).
struct SimCommand {
  enum class Kind : std::uint8_t { kFault = 0U, kClearFaults, kEStop, kEStopRelease };
  Kind kind{Kind::kFault};
  sil::FaultSpec fault{};  // kFault: t_s is the delay from now
};

// What tick() publishes for the soft side (copied through a seqlock).
struct SimStatus {
  double sim_time_s{0.0};
  std::uint64_t ticks{0U};
  std::uint64_t lag_ticks{0U};  // extra ticks run to catch up after overruns
  std::array<std::uint8_t, 2> host_state{};
  std::array<bool, 2> fixture_on{true, true};
  bool walking{false};
  std::uint16_t dead_reels{0U};    // bit r: slot r's reel has not ticked for stale_reel_ms
  std::uint16_t silent_slots{0U};  // bit r: no reel ever wrote slot r
  std::uint32_t active_faults{0U};
  std::uint64_t commands_applied{0U};
  std::uint64_t sync_ticks{0U};     // board ticks triggered (synchronous boards)
  std::uint64_t sync_timeouts{0U};  // of those, ticks some expected board did not answer in time
  std::uint64_t commands_dropped{0U};
  std::array<std::array<float, 8>, 2> tension_N{};
  std::array<std::array<float, 3>, 2> p_m{};
  std::array<float, 3> avatar_m{};
};

// The plant time owed after overruns, and how it is paid back. Paid at once, an overrun of a few
// ms ran that much plant in one burst on the reels' last commands: open loop, while a reel's 1 kHz
// tension loop expects its command to act within a period, so the burst itself shook the cables
// (reels latched tension collapses; each burst also overran the next deadlines). Spread out, the
// reels answer between the bites. At most max_owed ticks are owed (beyond, simulated time slips
// behind the wall clock and the ticks are counted as dropped); each wake-up pays at most per_tick.
struct CatchUp {
  std::uint64_t max_owed{20U};
  std::uint64_t per_tick{1U};
  std::uint64_t seen{0U};
  std::uint64_t owed{0U};
  std::uint64_t dropped{0U};
  // skipped_total: the timer's skipped deadlines so far. Returns the extra ticks to run now.
  [[nodiscard]] int take(std::uint64_t skipped_total) {
    const std::uint64_t fresh = skipped_total >= seen ? skipped_total - seen : 0U;
    seen = skipped_total;
    owed += fresh;
    if (owed > max_owed) {
      dropped += owed - max_owed;
      owed = max_owed;
    }
    const std::uint64_t now = owed < per_tick ? owed : per_tick;
    owed -= now;
    return static_cast<int>(now);
  }
};

// The bridge's view handed to tick() (the soft side fills it from DDS PlatformState).
struct HostView {
  std::array<std::uint8_t, 2> host_state{};                                   // control::HostState
  std::array<double, 12> world_from_lab{1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0};  // rotation row-major, translation
  bool fresh{false};
};

class LiveSim {
 public:
  [[nodiscard]] static std::unique_ptr<LiveSim> create(const LiveSimConfig& cfg, std::string& error);
  ~LiveSim();
  LiveSim(const LiveSim&) = delete;
  LiveSim& operator=(const LiveSim&) = delete;
  LiveSim(LiveSim&&) = delete;
  LiveSim& operator=(LiveSim&&) = delete;

  // One real-time tick of plant (plus `catch_up` more ticks after an overrun, bounded by the
  // caller). now_ns: CLOCK_MONOTONIC, stamped into the HIL sensors.
  void tick(std::int64_t now_ns, int catch_up);

  // Soft side -> tick(): wait-free; false (counted) when the queue is full.
  bool submit(const SimCommand& c);
  void set_host_view(const HostView& v);
  // tick() -> soft side; false if no consistent copy could be read.
  bool status(SimStatus& out) const;

  // Which faults the live system can inject here, and why not otherwise (empty: supported).
  [[nodiscard]] static std::string unsupported_reason(sil::FaultKind k);
  [[nodiscard]] const std::string& shm_name() const;
  // The flight recorder as CSV, oldest row first (not real-time: call it once tick() has stopped).
  [[nodiscard]] std::string write_recorder(const std::string& path) const;

 private:
  struct Impl;
  explicit LiveSim(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Parses one run-time command line: "fault KIND@DELAY_S[,key=value...]" (the SIL's --fault form,
// the time counted from now), "clear", "estop", "estop-release". Empty string on success, else a
// message naming the part.
[[nodiscard]] std::string parse_command(const std::string& line, SimCommand& out);

}  // namespace cdli::live
