// SPDX-License-Identifier: Apache-2.0
#pragma once
// The lockstep SIL of the whole machine: the MachinePlant (2 platforms x 8 reels, 10 kHz), 16
// real firmware cores (fw::ReelController, each on a SIL HAL bound to its plant reel), the
// shipped bus layout (2 in-memory buses per platform, 4 reels each, the F/T node on the first
// and the IMU node on the second), a host on each bus, and the fault injections.
//
// One call of step_ms() is one host period (1 ms), in this order:
//   for each plant step (plant_step_s, 10 per ms by default):
//     the simulated clock advances; every firmware core whose control period is due polls
//     (reads its ADC and encoder, handles the frames in its CAN ring, runs its tasks, sends its
//     status); the currents it commanded go to the plant; delayed frames due now are released;
//     the foot wrench is applied and the plant steps;
//   then the sensor nodes send the F/T and IMU samples, and the host cycle runs: it reads every
//   bus, computes the setpoints and sends one broadcast per bus.
// The in-memory bus delivers a frame into every other port's ring when send() returns and
// everything runs on one thread in a fixed order, so the same seed gives the same bits.

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cdli/control/machine_controller.hpp"
#include "cdli/mechanics/geometry.hpp"
#include "cdli/sil/faults.hpp"
#include "cdli/sim/gait_source.hpp"
#include "cdli/sim/machine_plant.hpp"
#include "cdli/sim/walker.hpp"
#include "cdli/vem/vem.hpp"

namespace cdli::fw {
class ReelController;
}

namespace cdli::sil {

inline constexpr int kPlatforms = 2;
inline constexpr int kReels = 16;
inline constexpr int kBuses = 4;

// Who runs the host cycle: the real control::MachineController on four control::ReelLinks (the
// default), or the SIL's own BusHost with constant OTD setpoints at the home pose (the reel- and
// bus-level tests that must not depend on the controller).
enum class HostKind : std::uint8_t { kController = 0U, kStatic };

enum class GaitKind : std::uint8_t { kNone = 0U, kFile, kParametric };

struct SilConfig {
  std::string machine_file;  // empty: the shipped host/config/cdli.yaml
  HostKind host{HostKind::kController};
  std::string scene_file;       // empty: no VEM (no contacts)
  double vem_latency_s{0.002};  // from the VEM's query to the host's hand-over
  double vem_contact_margin_m{vem::VemConfig{}.contact_margin_m};
  GaitKind gait{GaitKind::kNone};
  std::string gait_file;  // an OpenSim .mot (GaitKind::kFile)
  double gait_speed_m_s{1.2};
  double gait_cadence_steps_min{105.0};
  double body_mass_kg{67.0};
  double walk_from_s{0.5};  // the walker starts this long after the machine is ACTIVE
  // The host controller's configuration (HostKind::kController): the shipped defaults unless a
  // test or an option changes them.
  control::MachineControllerConfig controller{};
  double duration_s{5.0};
  std::uint64_t seed{1U};
  std::uint32_t fw_period_us{200U};  // the firmware's control period (the MCU's 5 kHz)
  // The controller's fastest loops matched to the reels' tension bandwidth at that period
  // (control::match_reel_bandwidth; no change at 5 kHz). False: `controller` as given.
  bool match_reel_bandwidth{true};
  double plant_step_s{1.0e-4};
  bool sensor_noise{true};
  bool reel_friction{true};  // false: frictionless reels (experiments: what the friction costs)
  // The reel firmware's friction and inertia feed-forward gains (NaN: the firmware's defaults);
  // 1 and 1 is the seed-era reel that feeds energy into the platform (docs/reel-control.md).
  double reel_ff_friction_gain{std::numeric_limits<double>::quiet_NaN()};
  double reel_ff_inertia_gain{std::numeric_limits<double>::quiet_NaN()};
  // A constant foot wrench per platform, in G_g about the F/T origin (the load of the static
  // tests; the walker replaces it when it runs), applied from foot_wrench_from_s on.
  std::array<mech::Wrench, 2> foot_wrench_G{mech::Wrench::Zero(), mech::Wrench::Zero()};
  double foot_wrench_from_s{0.1};  // measured from ACTIVE in controller mode
  // Linear rise of that wrench (0: a step). A foot loads the floor over ~0.1 s at heel strike
  // (10-15 body weights per second); a step of 1.1 BW onto a plate still in the air is no gait.
  double foot_wrench_ramp_s{0.0};
  std::vector<FaultSpec> faults;
  // The per-cable statistics start this long after the machine first runs (all reels ACTIVE):
  // 0 counts the switch from the firmware's pretension (held at exactly tau_min) too.
  double stats_from_s{0.0};
  // Record the traces (for the report's plots) every `trace_every_ms` host cycles; 0: none.
  int trace_every_ms{0};
};

struct CableStats {
  double min_N{1e300};
  double max_N{-1e300};
  double below_min_s{0.0};  // time below tau_min while the machine was running
  double slack_s{0.0};      // time at zero tension (stretch <= 0)
  double above_max_s{0.0};
  double err_sq_sum{0.0};  // (true tension - firmware command)^2 while ACTIVE
  double err_n{0.0};
  [[nodiscard]] double rms_error_N() const;
};

struct FaultOutcome {
  FaultSpec spec;
  bool injected{false};
  double fw_detect_s{-1.0};    // first firmware reaction (a fault bit or a latched state), after injection
  double host_detect_s{-1.0};  // first host reaction (fault seen in status, stale status, rejected frames)
  std::string fw_reaction;
  std::string host_reaction;
  bool cables_within_limits{true};  // every cable of the machine in [tau_min, tau_max] after injection
  double max_slack_s{0.0};          // longest time any cable spent below tau_min after injection
  double min_tension_N{1e300};
  double max_tension_N{-1e300};
};

struct TraceRow {
  double t_s;
  std::array<float, kReels> tension_N;
  std::array<float, kReels> command_N;
  std::array<float, 6> p_m;       // platform origins x, y, z of both platforms (truth)
  std::array<float, 6> p_d_m;     // the walker's desired foot positions
  std::array<float, 6> force_N;   // the foot's force on each platform, G_g (truth)
  std::array<float, 6> h_r_N;     // the host's rendered reaction force (HDR), G_g
  std::array<float, 2> stance;    // 1 in stance
  std::array<float, 3> avatar_m;  // the avatar's hip in the world
  // Per foot and merged contact (the seed's Fig. 13-15): |Gamma_r,i| (HDR reaction), |Gamma_a,i|
  // (the FOP's share of the foot's action), its cone condition -n^T G / |G|, |Gamma_f,i| (friction).
  std::array<std::array<float, 8>, 2> gamma_r_N;
  std::array<std::array<float, 8>, 2> gamma_a_N;
  std::array<std::array<float, 8>, 2> cone_cos;
  std::array<std::array<float, 8>, 2> gamma_f_N;
};

// The closed-loop figures (issue 7 section 7), from the plant's truth unless said otherwise.
struct LoopFigures {
  std::array<double, 2> max_penetration_m{0.0, 0.0};  // foot box below the scene's ground, in contact
  std::array<double, 2> mean_penetration_m{0.0, 0.0};
  std::array<double, 2> max_contact_force_N{0.0, 0.0};   // |h_a| force at the F/T truth
  std::array<double, 2> pose_est_error_max_m{0.0, 0.0};  // host DKP pose vs the plant
  std::array<double, 2> wrench_err_rms_N{0.0, 0.0};      // |commanded cable force - plant cable force| (truth)
  double min_otd_margin_N{1e300};
  std::uint64_t otd_scaled_cycles{0};
  std::uint64_t otd_infeasible_cycles{0};
  double max_setpoint_step_N{0.0};         // largest per-cycle change of any setpoint
  double max_switch_setpoint_step_N{0.0};  // the same, on a platform's cycles where its contact class changed
  // The same over the switch's cycle and the 20 after it (the class-switch blend, blend_s): a
  // transition that only moved its step to the next cycle shows here. It also holds the impact's
  // own rendering (a landing switches on its first contact).
  double max_switch_window_step_N{0.0};
  double max_switch_window_step_t_s{-1.0};
  int max_switch_window_step_reel{-1};
  double max_setpoint_step_t_s{-1.0};  // when each happened (simulated time), and on which reel
  double max_switch_setpoint_step_t_s{-1.0};
  int max_setpoint_step_reel{-1};
  int max_switch_setpoint_step_reel{-1};
  std::uint64_t class_switches{0};
  // Walk.
  double walk_time_s{0.0};
  double avatar_advance_m{0.0};
  // The walk while the machine rendered it: from its start until the host first left ACTIVE (a
  // braked machine holds the feet, so time after a stop would dilute the speed and the swing
  // force would be the walker pulling on a held plate). The speed and h_a are of this part.
  double walk_active_s{0.0};
  double avatar_advance_active_m{0.0};
  double avatar_speed_m_s{0.0};
  double gait_speed_m_s{0.0};
  int stairs_climbed{0};
  double max_avatar_z_m{0.0};
  std::array<double, 2> walker_mean_xy_m{0.0, 0.0};  // mean of both feet in the lab, vs the workspace centre
  std::array<double, 2> swing_h_a_rms_N{0.0, 0.0};   // while ACTIVE
  std::uint64_t vem_samples{0};
  std::string host_state;
  std::uint16_t hazards_left{0};
  std::uint16_t hazards_right{0};
  double t_active_s{-1.0};
};

struct SilSummary {
  LoopFigures loop{};
  double sim_time_s{0.0};
  double wall_time_s{0.0};
  double tau_min_N{0.0};
  double tau_max_N{0.0};
  std::array<CableStats, kReels> cables{};
  double min_tension_N{1e300};
  double max_tension_N{-1e300};
  bool all_within_limits{true};
  double worst_rms_error_N{0.0};
  int worst_rms_cable{-1};
  double rms_error_all_N{0.0};
  std::array<double, 2> max_pose_error_m{0.0, 0.0};  // |p - home| while running
  std::array<mech::Vec3, 2> final_p_m{};
  // Host cycle compute time (wall clock, not part of the deterministic outputs).
  double host_cycle_p50_us{0.0};
  double host_cycle_p99_us{0.0};
  double host_cycle_max_us{0.0};
  std::uint64_t frames_rejected_host{0U};
  std::uint64_t frames_rejected_fw{0U};
  std::vector<FaultOutcome> faults;
  // Wall time per component over the run (not deterministic): the plant's steps, the 16
  // firmware polls (their codec work included), the host cycle (ReelLinks' codecs included),
  // the VEM's queries, the walker, the sensor nodes' encoding.
  double time_plant_s{0.0};
  double time_firmware_s{0.0};
  double time_host_s{0.0};
  double time_vem_s{0.0};
  double time_walker_s{0.0};
  double time_sensors_s{0.0};
  std::uint64_t tension_hash{0U};  // FNV-1a of every cable's true tension bits, every 1 ms
  int reels_active{0};             // at the end
};

// The homing fixture (the real one is a mechanical stop): a stiff spring-damper on the F/T origin
// holding a platform at its home pose through boot, pretension and homing, released over
// kHomingFixtureRamp_s once the host is ACTIVE. The lockstep SIL and cdli-sim share it.
inline constexpr double kHomingFixtureRamp_s = 0.02;
[[nodiscard]] mech::Wrench homing_fixture_wrench(const mech::PlatformModel& pm, const sim::PlatformState& st);
// What the walker feels of a platform: the plant's true pose and the F/T origin's twist.
[[nodiscard]] sim::PlatformKinematics platform_truth(const mech::PlatformModel& pm, const sim::PlatformState& st);

// The walker's gait of a configuration: the file (scaled to the body mass) or the parametric
// gait; std::nullopt and a message on a bad file or parameter. The lockstep SIL and cdli-sim
// build their walkers with it.
[[nodiscard]] std::optional<sim::GaitSource> make_gait_source(GaitKind kind, const std::string& file, double speed_m_s,
                                                              double cadence_steps_min, double body_mass_kg,
                                                              std::string& error);

class Sil {
 public:
  // Builds everything; on a bad configuration returns nullptr and a message in `error`.
  [[nodiscard]] static std::unique_ptr<Sil> create(const SilConfig& cfg, std::string& error);
  ~Sil();
  Sil(const Sil&) = delete;
  Sil& operator=(const Sil&) = delete;
  Sil(Sil&&) = delete;
  Sil& operator=(Sil&&) = delete;

  void step_ms();
  // Runs to cfg.duration_s; `progress(fraction)` is called every 100 ms of simulated time.
  void run(void (*progress)(double, void*) = nullptr, void* user = nullptr);
  [[nodiscard]] double time_s() const;
  [[nodiscard]] const SilSummary& summary();
  [[nodiscard]] const std::vector<TraceRow>& trace() const;

  [[nodiscard]] sim::MachinePlant& plant();
  [[nodiscard]] const fw::ReelController& reel(int i) const;
  [[nodiscard]] const mech::Machine& machine() const;
  // The host state as a name ("ACTIVE", ...); "static" for HostKind::kStatic.
  [[nodiscard]] std::string host_state() const;
  // The host controller (nullptr for HostKind::kStatic).
  [[nodiscard]] const control::MachineController* controller() const;
  // The walker's last output (nullptr until it walks).
  [[nodiscard]] const sim::WalkerOutput* walker_output() const;
  // The operator's controlled stop of both platforms (HostKind::kController; nothing otherwise).
  void operator_stop();

 private:
  struct Impl;
  explicit Sil(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace cdli::sil
