// SPDX-License-Identifier: Apache-2.0
#include "cdli/control/machine_controller.hpp"

#include <cmath>

namespace cdli::control {

using protocol::ReelState;
using protocol::SetpointMode;

const char* to_string(StopPhase p) noexcept {
  switch (p) {
    case StopPhase::kNone:
      return "none";
    case StopPhase::kHold:
      return "hold";
    case StopPhase::kRamp:
      return "ramp";
    case StopPhase::kDisarm:
      return "disarm";
    case StopPhase::kStopped:
      return "stopped";
  }
  return "?";
}

namespace {

SequencerConfig with_cable(SequencerConfig c, const mech::Machine& m, const PlatformControllerConfig& pc) {
  // Homing and the DKP must agree on what a reel's length means (unstretched, from the encoder).
  c.cable_EA_N = pc.elastic_correction ? m.reel.cable_EA_N : 0.0;
  return c;
}

std::array<double, kReelsPerPlatform> home_lengths(const mech::Machine& m, int k) {
  mech::Kinematics kin;
  const mech::PlatformModel& pm = m.platform[static_cast<std::size_t>(k)];
  mech::ikp(pm, pm.home, kin);
  std::array<double, kReelsPerPlatform> out{};
  for (int i = 0; i < kReelsPerPlatform; ++i) out[static_cast<std::size_t>(i)] = kin.rho_m(i);
  return out;
}

bool latched(ReelState s) {
  return s == ReelState::kTimeout || s == ReelState::kFault || s == ReelState::kEStop;
}

constexpr std::uint8_t kFtFaultBit = 1U << 1U;   // FtWrench.status bit 1: sensor fault
constexpr std::uint8_t kImuFaultBit = 1U << 1U;  // ImuSample.status bit 1

}  // namespace

double SampleClock::update(std::uint32_t age, std::uint8_t seq, double now_s) {
  if (age != 0U) {
    // Nothing new: the newest sample keeps its time. The silence is counted so that a counter that
    // may have wrapped (128 periods) re-anchors on the cycle's time instead.
    if (silent_ < 0xFFFFFFFFU) ++silent_;
    return have_ ? t_s_ : now_s;
  }
  const bool wrapped = silent_ >= 127U;
  silent_ = 0U;
  if (!have_ || wrapped) {
    t_s_ = now_s;
  } else {
    // The periods since the last sample; 0 is the same frame again (its time stands).
    const auto periods = static_cast<std::uint8_t>(seq - seq_);
    t_s_ += static_cast<double>(periods) * period_s_;
  }
  seq_ = seq;
  have_ = true;
  return t_s_;
}

namespace {
// Parking ends on the F/T's first load: a machine run without the sensors (a rig of reels on their
// own cable models, no platform) would stay parked, holding a pose its DKP makes up.
PlatformControllerConfig platform_config(const MachineControllerConfig& cfg) {
  PlatformControllerConfig p = cfg.platform;
  if (!cfg.require_sensors) p.park_until_loaded = false;
  return p;
}
}  // namespace

MachineController::MachineController(const mech::Machine& machine, std::array<ReelLink*, 4> links,
                                     const MachineControllerConfig& cfg)
    : machine_(machine),
      cfg_(cfg),
      links_(links),
      pc_{{PlatformController(machine, 0, platform_config(cfg)), PlatformController(machine, 1, platform_config(cfg))}},
      seq_{{Sequencer({links[0], links[1]}, home_lengths(machine, 0), with_cable(cfg.sequencer, machine, cfg.platform)),
            Sequencer({links[2], links[3]}, home_lengths(machine, 1),
                      with_cable(cfg.sequencer, machine, cfg.platform))}},
      imu_clock_{{SampleClock(cfg.imu_period_s), SampleClock(cfg.imu_period_s)}},
      washout_(cfg.washout) {
  // The home pose must hold the platform with margin (self-test): the OTD of its weight there.
  for (int k = 0; k < 2; ++k) {
    const mech::PlatformModel& pm = machine_.platform[static_cast<std::size_t>(k)];
    mech::Kinematics kin;
    mech::ikp(pm, pm.home, kin);
    mech::OtdProblem prob;
    prob.W = kin.W_cm;
    prob.h = pc_[static_cast<std::size_t>(k)].weight_hold_cm();
    prob.tau_min.setConstant(machine_.tension_min_N + cfg_.platform.otd_margin_N);
    prob.tau_max.setConstant(machine_.tension_max_N - cfg_.platform.otd_margin_N);
    const mech::OtdResult r = mech::solve_otd(prob);
    home_ok_[static_cast<std::size_t>(k)] = r.status == mech::OtdStatus::Ok && r.margin_N > 0.0;
  }
  for (auto& r : out_.platform) r = PlatformReport{};
}

void MachineController::fill_inputs(int k, double now_s, double dt_s, const haptics::ContactSet* set) {
  const auto ku = static_cast<std::size_t>(k);
  PlatformInputs& in = in_[ku];
  ReelLink* a = links_[2 * ku];
  ReelLink* b = links_[2 * ku + 1];
  in.equality_cables = 0;
  for (std::uint8_t n = 0; n < kReelsPerPlatform; ++n) {
    ReelLink* l = (a != nullptr && a->has_node(n)) ? a : ((b != nullptr && b->has_node(n)) ? b : nullptr);
    ReelInput r{};
    if (l != nullptr) {
      const ReelFeedback& fb = l->reel(n);
      r.length_m = fb.status.length_m;
      r.tension_N = static_cast<double>(fb.status.tension_N);
      r.velocity_m_s = static_cast<double>(fb.status.velocity_mps);
      r.state = static_cast<ReelState>(fb.status.state <= 7U ? fb.status.state : 0U);
      r.faults = fb.status.faults;
      r.valid = fb.status_age <= cfg_.safety.reel_stale_cycles;
    }
    // What the reel holds: the last track setpoint, tau_min in the hold modes, unknown otherwise.
    const PlatformReport& rep = out_.platform[ku];
    if (rep.setpoints_sent && rep.mode == SetpointMode::kTrack) {
      r.setpoint_N = rep.setpoints_N(n);
    } else if (rep.setpoints_sent && rep.mode == SetpointMode::kHoldMinimum) {
      r.setpoint_N = machine_.tension_min_N;
    } else {
      r.setpoint_N = -1.0;
    }
    in.reels[n] = r;
    if (cfg_.safety.redistribute_lost_reel && tracking_[ku] && (latched(r.state) || !r.valid)) {
      // A lost reel holds tau_min by its own safe action: the OTD counts its cable at tau_min
      // and distributes the wrench on the other seven while that is feasible.
      in.equality_cables = static_cast<std::uint8_t>(in.equality_cables | (1U << n));
    }
  }
  in.ft_valid = false;
  in.imu_valid = false;
  for (ReelLink* l : {a, b}) {
    if (l == nullptr) continue;
    const SensorFeedback& s = l->sensors();
    if (l->config().ft_node) {
      in.ft_valid = s.ft_age <= cfg_.sensor_fresh_cycles && (s.ft.status & kFtFaultBit) == 0U;
      for (int i = 0; i < 3; ++i) {
        in.ft_sensor(i) = static_cast<double>(s.ft.force_N_PF[static_cast<std::size_t>(i)]);
        in.ft_sensor(3 + i) = static_cast<double>(s.ft.moment_Nm_PF[static_cast<std::size_t>(i)]);
      }
    }
    if (l->config().imu_node) {
      in.imu_valid = s.imu_age <= cfg_.sensor_fresh_cycles && (s.imu.status & kImuFaultBit) == 0U;
      for (int i = 0; i < 3; ++i) {
        in.imu.specific_force_imu_m_s2(i) = static_cast<double>(s.imu.accel_mps2[static_cast<std::size_t>(i)]);
        in.imu.gyro_imu_rad_s(i) = static_cast<double>(s.imu.gyro_radps[static_cast<std::size_t>(i)]);
      }
      // The sample's time on the IMU's own clock (SampleClock): a repeat keeps its time exactly.
      in.imu.t_s = imu_clock_[static_cast<std::size_t>(k)].update(s.imu_age, s.imu.seq, now_s);
    }
  }
  in.contact_set = set;
  in.twist_d_G.setZero();
  in.twist_d_G(0) = out_.washout.v_cmd_G[ku].x();
  in.twist_d_G(1) = out_.washout.v_cmd_G[ku].y();
  in.now_s = now_s;
  in.dt_s = dt_s;
}

std::uint16_t MachineController::detect(int k) {
  const auto ku = static_cast<std::size_t>(k);
  const PlatformOutputs& o = pc_[ku].output();
  const PlatformCounters& c = pc_[ku].counters();
  const SafetyConfig& S = cfg_.safety;
  std::uint16_t h = 0;
  const SeqPhase ph = seq_[ku].phase();
  const bool energised = tracking_[ku] || ph == SeqPhase::kArming || ph == SeqPhase::kHoming ||
                         ph == SeqPhase::kArmed || ph == SeqPhase::kTracking || ph == SeqPhase::kActive;
  if (o.vem == haptics::VemState::kFrozen || o.vem == haptics::VemState::kStopped) h |= kHazVemSilent;
  if (seq_[ku].failed()) h |= kHazSequence;
  if (!energised) return h;
  std::uint8_t silent = 0U;
  for (std::size_t n = 0; n < in_[ku].reels.size(); ++n) {
    const ReelInput& r = in_[ku].reels[n];
    if (!r.valid) silent = static_cast<std::uint8_t>(silent | (1U << n));
    if (latched(r.state) || r.faults != 0U) h |= kHazReelFault;
  }
  if (silent != 0U) h |= kHazReelSilent;
  out_.platform[ku].silent_reels = static_cast<std::uint8_t>(out_.platform[ku].silent_reels | silent);
  if (!tracking_[ku]) return h;
  if (c.dkp_fail_run >= S.dkp_fail_cycles) h |= kHazDkp;
  if (c.otd_infeasible_run >= S.otd_infeasible_cycles) h |= kHazOtd;
  wrench_run_[ku] = (o.flags & kFlagFtOverLimit) != 0U ? wrench_run_[ku] + 1U : 0U;
  if (wrench_run_[ku] >= S.wrench_cycles) h |= kHazWrench;
  if ((o.flags & kFlagOutOfWorkspace) != 0U) h |= kHazWorkspace;
  const bool sensor_bad =
      cfg_.require_sensors && (o.flags & (kFlagFtInvalid | kFlagFtRejected | kFlagImuInvalid)) != 0U;
  sensor_run_[ku] = sensor_bad ? sensor_run_[ku] + 1U : 0U;
  if (sensor_run_[ku] >= S.sensor_stale_cycles) h |= kHazSensor;
  return h;
}

void MachineController::begin_stop(int k, std::uint16_t hazards, double now_s) {
  const auto ku = static_cast<std::size_t>(k);
  PlatformReport& rep = out_.platform[ku];
  rep.hazards = static_cast<std::uint16_t>(rep.hazards | hazards);
  if (rep.first_hazard_s < 0.0) rep.first_hazard_s = now_s;
  if (rep.stop != StopPhase::kNone) return;
  const SeqPhase ph = seq_[ku].phase();
  const bool energised = tracking_[ku] || ph == SeqPhase::kArming || ph == SeqPhase::kHoming ||
                         ph == SeqPhase::kArmed || ph == SeqPhase::kTracking || ph == SeqPhase::kActive;
  seq_[ku].abort();
  stop_t_s_[ku] = 0.0;
  stop_cycles_[ku] = 0;
  if (tracking_[ku]) {
    pc_[ku].set_hold(true);
    rep.stop = StopPhase::kHold;
  } else {
    // Armed but not tracking: the reels hold tau_min already; disarm them.
    rep.stop = energised ? StopPhase::kDisarm : StopPhase::kStopped;
  }
}

void MachineController::run_stop(int k, double dt_s) {
  const auto ku = static_cast<std::size_t>(k);
  PlatformReport& rep = out_.platform[ku];
  const SafetyConfig& S = cfg_.safety;
  ++stop_cycles_[ku];
  stop_t_s_[ku] += dt_s;
  switch (rep.stop) {
    case StopPhase::kHold:
      stop_tau_N_[ku] = pc_[ku].output().tau_N;
      if (stop_t_s_[ku] >= S.hold_s) {
        rep.stop = S.ramp_to_pretension ? StopPhase::kRamp : StopPhase::kDisarm;
        stop_cycles_[ku] = 0;
      }
      break;
    case StopPhase::kRamp: {
      const double lo = machine_.tension_min_N;
      bool done = true;
      for (int i = 0; i < kCables; ++i) {
        double& t = stop_tau_N_[ku](i);
        t = std::max(lo, t - S.ramp_N_per_s * dt_s);
        if (t > lo) done = false;
      }
      if (done) {
        rep.stop = StopPhase::kDisarm;
        stop_cycles_[ku] = 0;
      }
      break;
    }
    case StopPhase::kDisarm: {
      bool all_idle = true;
      for (std::uint8_t n = 0; n < kReelsPerPlatform; ++n) {
        const ReelInput& r = in_[ku].reels[n];
        const bool safe = r.valid && (r.state == ReelState::kIdle || latched(r.state));
        if (!safe) {
          all_idle = false;
          if (stop_cycles_[ku] % 10U == 1U) {
            ReelLink* l = links_[2 * ku]->has_node(n) ? links_[2 * ku] : links_[2 * ku + 1];
            (void)l->command(n, protocol::Command::kDisarm);
          }
        }
      }
      if (all_idle || stop_cycles_[ku] > S.disarm_cycles) {
        rep.stop = StopPhase::kStopped;
        tracking_[ku] = false;
        pc_[ku].set_hold(false);
      }
      break;
    }
    case StopPhase::kNone:
    case StopPhase::kStopped:
      break;
  }
}

void MachineController::send(int k) {
  const auto ku = static_cast<std::size_t>(k);
  PlatformReport& rep = out_.platform[ku];
  ReelLink* a = links_[2 * ku];
  ReelLink* b = links_[2 * ku + 1];
  for (ReelLink* l : {a, b}) {
    if (l != nullptr) (void)l->heartbeat(out_.state);
  }
  rep.setpoints_sent = false;
  if (out_.state == HostState::kEStop) return;
  bool send_sp = false;
  SetpointMode mode = SetpointMode::kHoldMinimum;
  Tensions tau = Tensions::Constant(machine_.tension_min_N);
  switch (rep.stop) {
    case StopPhase::kNone: {
      const SeqRequest req = seq_req_[ku];
      if (tracking_[ku]) {
        send_sp = true;
        mode = SetpointMode::kTrack;
        tau = pc_[ku].output().tau_N;
      } else if (req.send_setpoints) {
        send_sp = true;
        mode = SetpointMode::kHoldMinimum;
      }
      break;
    }
    case StopPhase::kHold:
      send_sp = true;
      mode = SetpointMode::kTrack;
      tau = pc_[ku].output().tau_N;
      break;
    case StopPhase::kRamp:
      send_sp = true;
      mode = SetpointMode::kTrack;
      tau = stop_tau_N_[ku];
      break;
    case StopPhase::kDisarm:
      send_sp = true;
      mode = SetpointMode::kDisabled;
      break;
    case StopPhase::kStopped:
      break;
  }
  if (!send_sp) return;
  std::array<double, kReelsPerPlatform> t{};
  for (int i = 0; i < kCables; ++i) t[static_cast<std::size_t>(i)] = tau(i);
  for (ReelLink* l : {a, b}) {
    if (l != nullptr) (void)l->setpoints(mode, t, cycle16_);
  }
  rep.mode = mode;
  rep.setpoints_N = tau;
  rep.setpoints_sent = true;
}

bool MachineController::self_test_passed() {
  for (int k = 0; k < 2; ++k) {
    const auto ku = static_cast<std::size_t>(k);
    if (!seq_[ku].reached(SeqPhase::kNodesReady)) {
      reason_ = "self-test: waiting for the reels' heartbeats and statuses";
      return false;
    }
    if (!home_ok_[ku]) {
      reason_ = "self-test: the home pose is not wrench-feasible";
      return false;
    }
    if (!cfg_.require_sensors) continue;
    const PlatformInputs& in = in_[ku];
    if (!in.ft_valid || !in.ft_sensor.allFinite() ||
        in.ft_sensor.head<3>().norm() > cfg_.platform.limits.ft_max_force_N ||
        in.ft_sensor.tail<3>().norm() > cfg_.platform.limits.ft_max_moment_Nm) {
      reason_ = "self-test: no plausible F/T reading";
      return false;
    }
    const double g = in.imu.specific_force_imu_m_s2.norm();
    if (!in.imu_valid || !(g > 0.5 * mech::kGravity_m_s2 && g < 1.5 * mech::kGravity_m_s2) ||
        !(in.imu.gyro_imu_rad_s.norm() < 1.0)) {
      reason_ = "self-test: no plausible IMU sample (at rest: |specific force| = g, no rotation)";
      return false;
    }
  }
  reason_ = "";
  return true;
}

const MachineOutputs& MachineController::step(double now_s, double dt_s,
                                              const std::array<const haptics::ContactSet*, 2>& sets) {
  ++out_.cycle;
  ++cycle16_;
  now_s_ = now_s;
  if (!std::isfinite(dt_s) || dt_s <= 0.0 || dt_s > cfg_.platform.max_dt_s) dt_s = cfg_.platform.nominal_dt_s;
  for (ReelLink* l : links_) {
    if (l != nullptr) l->poll();
  }
  for (int k = 0; k < 2; ++k) fill_inputs(k, now_s, dt_s, sets[static_cast<std::size_t>(k)]);
  out_.vem_event = false;
  for (int k = 0; k < 2; ++k) {
    const PlatformOutputs& o = pc_[static_cast<std::size_t>(k)].step(in_[static_cast<std::size_t>(k)]);
    out_.vem_event = out_.vem_event || o.vem_event;
  }

  // The washout from this cycle's poses and loads; its command applies from the next cycle.
  bool stopping = false;
  std::array<haptics::WashoutFoot, 2> feet{};
  for (int k = 0; k < 2; ++k) {
    const auto ku = static_cast<std::size_t>(k);
    const PlatformOutputs& o = pc_[ku].output();
    feet[ku].p_G = o.pose.p.head<2>();
    feet[ku].load_N = std::max(0.0, o.load_N);
    if (out_.platform[ku].stop != StopPhase::kNone || o.vem == haptics::VemState::kFrozen ||
        o.vem == haptics::VemState::kStopped) {
      stopping = true;
    }
  }
  washout_.set_stopping(stopping || out_.state == HostState::kSafeStop || out_.state == HostState::kEStop);
  out_.washout = washout_.step(feet, dt_s);
  for (int k = 0; k < 2; ++k) {
    if (!tracking_[static_cast<std::size_t>(k)]) out_.washout.v_cmd_G[static_cast<std::size_t>(k)].setZero();
  }

  // The sequencers, then the hazards, then the state machine.
  for (int k = 0; k < 2; ++k) {
    const auto ku = static_cast<std::size_t>(k);
    seq_req_[ku] = seq_[ku].step();
    if (seq_[ku].reached(SeqPhase::kArmed) && !homed_[ku]) {
      // Homing is done: the platform is at its home pose (the fixture); the DKP starts there.
      homed_[ku] = true;
      pc_[ku].reset(machine_.platform[ku].home);
    }
    if (seq_[ku].failed() && reason_[0] == '\0') reason_ = "the boot-to-active sequence failed (see sequencer)";
  }
  if (out_.state != HostState::kEStop) {
    for (int k = 0; k < 2; ++k) {
      const auto ku = static_cast<std::size_t>(k);
      PlatformReport& rep = out_.platform[ku];
      rep.hazards_now = detect(k);
      rep.equality_cables = in_[ku].equality_cables;
      if (rep.hazards_now != 0U) {
        rep.hazards = static_cast<std::uint16_t>(rep.hazards | rep.hazards_now);
        if (rep.first_hazard_s < 0.0) rep.first_hazard_s = now_s;
      }
      auto stop_causes = static_cast<std::uint16_t>(rep.hazards_now & ~kHazVemSilent);
      // The reel-silent ride-through (SafetyConfig::reel_silent_stop_cycles).
      if ((rep.hazards_now & kHazReelSilent) != 0U) {
        if (rep.silent_run < 0xFFFFFFFFU) ++rep.silent_run;
        if (tracking_[ku] && rep.stop == StopPhase::kNone && rep.silent_run < cfg_.safety.reel_silent_stop_cycles) {
          stop_causes = static_cast<std::uint16_t>(stop_causes & ~kHazReelSilent);
        }
      } else if (rep.silent_run > 0U) {
        if (rep.stop == StopPhase::kNone) {
          // Heard again, and not latched or faulted (that is kHazReelFault, a stop): re-admitted.
          ++rep.reel_silent_recoveries;
          rep.readmitted_reels = rep.silent_reels;
          rep.readmitted_after_cycles = rep.silent_run;
          rep.hazards = static_cast<std::uint16_t>(rep.hazards & ~kHazReelSilent);
          if (rep.hazards == 0U) rep.first_hazard_s = -1.0;
        }
        rep.silent_run = 0U;
        rep.silent_reels = 0U;
      }
      const bool in_sequence = out_.state == HostState::kReady || out_.state == HostState::kArmed ||
                               out_.state == HostState::kActive || out_.state == HostState::kSafeStop;
      if (stop_causes != 0U && rep.stop == StopPhase::kNone && in_sequence) {
        begin_stop(k, stop_causes, now_s);
        set_state(HostState::kSafeStop);
      }
      if (rep.stop != StopPhase::kNone) run_stop(k, dt_s);
    }
  }

  switch (out_.state) {
    case HostState::kBoot:
      for (auto& s : seq_) s.start(SeqPhase::kNodesReady);
      set_state(HostState::kSelfTest);
      break;
    case HostState::kSelfTest:
      for (auto& s : seq_) {
        if (s.failed()) s.start(SeqPhase::kNodesReady);  // retried; the reason stays visible
      }
      if (self_test_passed()) set_state(HostState::kReady);
      break;
    case HostState::kReady:
      if (seq_[0].reached(SeqPhase::kArmed) && seq_[1].reached(SeqPhase::kArmed)) set_state(HostState::kArmed);
      break;
    case HostState::kArmed:
      if (seq_[0].done() && seq_[1].done()) set_state(HostState::kActive);
      break;
    case HostState::kActive:
    case HostState::kSafeStop:
      break;
    case HostState::kEStop:
      if (estop_countdown_ == 0U) {
        for (ReelLink* l : links_) {
          if (l != nullptr) (void)l->estop(2U, 0xFFU);
        }
        estop_countdown_ = cfg_.safety.estop_repeat_cycles;
      }
      --estop_countdown_;
      break;
  }
  for (int k = 0; k < 2; ++k) send(k);
  return out_;
}

bool MachineController::arm() {
  if (out_.state != HostState::kReady) {
    reason_ = "arm: refused, the host is not READY";
    return false;
  }
  for (int k = 0; k < 2; ++k) {
    homed_[static_cast<std::size_t>(k)] = false;
    seq_[static_cast<std::size_t>(k)].resume(SeqPhase::kArmed);
  }
  reason_ = "";
  return true;
}

bool MachineController::activate() {
  if (out_.state != HostState::kArmed) {
    reason_ = "activate: refused, the host is not ARMED";
    return false;
  }
  for (int k = 0; k < 2; ++k) {
    seq_[static_cast<std::size_t>(k)].resume(SeqPhase::kActive);
    tracking_[static_cast<std::size_t>(k)] = true;
  }
  reason_ = "";
  return true;
}

void MachineController::stop() {
  // Nothing is energised before arming: there is nothing to stop.
  if (out_.state == HostState::kEStop || out_.state == HostState::kBoot || out_.state == HostState::kSelfTest ||
      (out_.state == HostState::kReady && !seq_[0].failed() && !seq_[1].failed() &&
       seq_[0].reached(SeqPhase::kNodesReady) && seq_[1].reached(SeqPhase::kNodesReady))) {
    return;
  }
  for (int k = 0; k < 2; ++k) begin_stop(k, kHazOperator, now_s_);
  set_state(HostState::kSafeStop);
}

void MachineController::estop() {
  for (int k = 0; k < 2; ++k) {
    const auto ku = static_cast<std::size_t>(k);
    seq_[ku].abort();
    tracking_[ku] = false;
    pc_[ku].set_hold(false);
    out_.platform[ku].hazards = static_cast<std::uint16_t>(out_.platform[ku].hazards | kHazOperator);
    if (out_.platform[ku].first_hazard_s < 0.0) out_.platform[ku].first_hazard_s = now_s_;
  }
  estop_countdown_ = 0;
  set_state(HostState::kEStop);
}

bool MachineController::reset() {
  if (out_.state == HostState::kSafeStop) {
    for (const PlatformReport& r : out_.platform) {
      if (r.stop != StopPhase::kNone && r.stop != StopPhase::kStopped) {
        reason_ = "reset: refused, a controlled stop is still running";
        return false;
      }
    }
  } else if (out_.state != HostState::kEStop) {
    reason_ = "reset: refused, nothing to reset";
    return false;
  }
  for (int k = 0; k < 2; ++k) {
    const auto ku = static_cast<std::size_t>(k);
    out_.platform[ku] = PlatformReport{};
    tracking_[ku] = false;
    homed_[ku] = false;
    wrench_run_[ku] = 0;
    sensor_run_[ku] = 0;
    pc_[ku].set_hold(false);
    seq_[ku].start(SeqPhase::kNodesReady);
  }
  washout_.reset();
  reason_ = "";
  set_state(HostState::kSelfTest);
  return true;
}

}  // namespace cdli::control
