// SPDX-License-Identifier: Apache-2.0
#include "cdli/sil/sil.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>

#include "can/can_backends.hpp"
#include "cdli/control/machine_controller.hpp"
#include "cdli/mechanics/compensation.hpp"
#include "cdli/mechanics/kinematics.hpp"
#include "cdli/mechanics/otd.hpp"
#include "cdli/sil/bus_host.hpp"
#include "cdli/sil/fault_port.hpp"
#include "cdli/sil/sil_hal.hpp"
#include "cdli/sim/walker.hpp"
#include "cdli/vem/vem.hpp"
#include "core/param_store.hpp"
#include "core/reel_controller.hpp"
#include "core/tension_control.hpp"

namespace cdli::sil {

double CableStats::rms_error_N() const {
  return (err_n > 0.0) ? std::sqrt(err_sq_sum / err_n) : 0.0;
}

namespace {

// Each Sil gets its own bus names, so two instances in one process never share a bus.
std::atomic<std::uint64_t> g_instance{0U};
// The class-switch window of the report: the switch's cycle and the blend after it (20 ms).
constexpr int kSwitchWindowCycles = 20;

struct ReelNode {
  PlantReelIo io;
  SimWatchdog wd;
  SimStorage storage;
  SimReset reset;
  SimEStop estop;
  fw::hal::BoardFacts facts;
  std::unique_ptr<FaultCanPort> port;
  std::unique_ptr<fw::hal::Hal> hal;
  std::unique_ptr<fw::ReelController> ctl;
  ReelNode(plant::ReelPlant& p, std::uint32_t period_us) : io(p), facts(sil_board_facts(period_us)) {}
};

std::uint64_t fnv1a(std::uint64_t h, const void* data, std::size_t n) {
  const auto* b = static_cast<const std::uint8_t*>(data);
  for (std::size_t i = 0; i < n; ++i) {
    h ^= b[i];
    h *= 0x100000001B3ULL;
  }
  return h;
}

bool latched(std::uint8_t s) {
  return fw::is_latched(static_cast<protocol::ReelState>(s));
}

std::string fault_bits(std::uint16_t bits) {
  std::string out;
  for (int b = 0; b < 16; ++b) {
    if ((bits & (1U << static_cast<unsigned>(b))) != 0U) {
      out += std::string(out.empty() ? "" : "+") + protocol::kFaultBitNames[b];
    }
  }
  return out.empty() ? "none" : out;
}

const char* state_name(protocol::ReelState s) {
  switch (s) {
    case protocol::ReelState::kBoot:
      return "BOOT";
    case protocol::ReelState::kSelfTest:
      return "SELF_TEST";
    case protocol::ReelState::kIdle:
      return "IDLE";
    case protocol::ReelState::kPretension:
      return "PRETENSION";
    case protocol::ReelState::kActive:
      return "ACTIVE";
    case protocol::ReelState::kTimeout:
      return "TIMEOUT";
    case protocol::ReelState::kFault:
      return "FAULT";
    case protocol::ReelState::kEStop:
      return "ESTOP";
  }
  return "?";
}

}  // namespace

namespace {
// Index casts of an int computed first (so no narrower arithmetic is widened).
std::size_t uz(int i) {
  return static_cast<std::size_t>(i);
}
Eigen::Index ix(int i) {
  return static_cast<Eigen::Index>(i);
}
using Clock = std::chrono::steady_clock;
double seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}
}  // namespace

struct Sil::Impl {
  static constexpr double kFixtureTension_N = 100.0;
  SilConfig cfg;
  mech::Machine machine;
  std::unique_ptr<sim::MachinePlant> plant;
  SimClock clock;
  std::array<std::unique_ptr<ReelNode>, kReels> reels;
  std::array<std::unique_ptr<FaultCanPort>, kBuses> host_ports;
  std::array<std::unique_ptr<BusHost>, kBuses> hosts;
  std::array<std::unique_ptr<can::CanPort>, kBuses> sensor_ports;
  std::array<std::unique_ptr<SensorNode>, kBuses> sensors;
  std::array<mech::Tensions, 2> setpoints{};
  // Controller mode.
  std::array<std::unique_ptr<control::ReelLink>, kBuses> links;
  std::unique_ptr<control::MachineController> mc;
  std::unique_ptr<vem::Vem> vem;
  std::unique_ptr<sim::Walker> walker;
  Eigen::Isometry3d scene_from_world{Eigen::Isometry3d::Identity()};  // lab height of the ground
  struct PendingSet {
    double due_s{0.0};
    haptics::ContactSet set{};
  };
  static constexpr std::size_t kSetQueue = 32U;
  std::array<std::array<PendingSet, kSetQueue>, 2> set_q{};
  std::array<std::size_t, 2> set_head{};
  std::array<std::size_t, 2> set_count{};
  std::array<haptics::ContactSet, 2> handed{};
  double next_vem_s{0.0};
  double t_active_s{-1.0};
  double fixture_release{1.0};  // 1: the homing fixture holds the platforms; ramps to 0 after ACTIVE
  sim::WalkerOutput wout{};
  bool walking{false};
  double walk_t0_s{0.0};
  mech::Vec3 avatar0{mech::Vec3::Zero()};
  std::array<mech::Tensions, 2> last_sp{};
  std::array<haptics::ClassVector, 2> last_classes{};
  std::array<int, 2> since_switch{1000000, 1000000};  // cycles since the platform's last class switch
  bool have_last_sp{false};
  bool walk_still_active{true};  // walking and the host has not left ACTIVE since
  double swing_sq[2]{0.0, 0.0};
  double swing_n[2]{0.0, 0.0};
  double walker_sum[2]{0.0, 0.0};
  double walker_n{0.0};
  double pen_sum[2]{0.0, 0.0};
  double pen_n[2]{0.0, 0.0};
  double wrench_sq[2]{0.0, 0.0};
  double wrench_n{0.0};
  std::array<mech::Wrench, 2> applied{};  // the foot's own wrench last applied (truth)
  std::array<mech::Wrench, 2>
      fixture{};  // the homing fixture's wrench last applied  // the foot wrench last applied to the plant (truth)
  std::array<bool, 2> stop{false, false};
  std::array<double, 2> stop_since_s{-1.0, -1.0};
  std::uint32_t step_us{100U};
  int substeps{10};
  std::uint64_t cycles{0U};
  double t_running_s{-1.0};  // when every reel first reported ACTIVE to the host
  SilSummary sum{};
  std::vector<double> host_us;
  std::vector<TraceRow> trace;
  std::vector<FaultOutcome> outcomes;
  std::vector<bool> active_fault;
  std::array<double, kReels> below_run_s{};  // current run of time below tau_min, per cable
  std::array<std::uint32_t, kBuses> host_rejected_at_inject{};
  std::array<std::uint32_t, kReels> fw_rejected_at_inject{};

  [[nodiscard]] double now_s() const { return static_cast<double>(cycles) * 1.0e-3; }
  [[nodiscard]] static int bus_of(int reel) { return (reel / 8) * 2 + (reel % 8) / 4; }

  void compute_static_setpoints() {
    for (int k = 0; k < 2; ++k) {
      const auto& pm = machine.platform[static_cast<std::size_t>(k)];
      mech::Kinematics kin;
      mech::ikp(pm, pm.home, kin);
      mech::OtdProblem prob;
      prob.W = kin.W_cm;
      // The cables carry the weight and the constant foot load, both moved to the centre of mass.
      const mech::Vec3 cm = pm.home.p + pm.home.Q * pm.com_PF;
      const mech::Wrench foot_cm = mech::shift_wrench(cfg.foot_wrench_G[static_cast<std::size_t>(k)], pm.home.p, cm);
      prob.h = -(mech::weight_wrench_cm(pm) + foot_cm);
      prob.tau_min.setConstant(machine.tension_min_N + 40.0);
      prob.tau_max.setConstant(machine.tension_max_N - 100.0);
      const mech::OtdResult r = mech::solve_otd(prob);
      setpoints[static_cast<std::size_t>(k)] = r.tau;
    }
  }

  void apply_fault(FaultOutcome& o, bool on) {
    const FaultSpec& f = o.spec;
    if (is_reel_fault(f.kind)) {
      const int k = f.reel / 8;
      const int j = f.reel % 8;
      plant::ReelPlant& rp = plant->reel(k, j);
      ReelNode& n = *reels[static_cast<std::size_t>(f.reel)];
      switch (f.kind) {
        case FaultKind::kCableCut:
          if (on) rp.cut_cable();
          break;
        case FaultKind::kAdcStuck:
          rp.freeze_adc(on);
          break;
        case FaultKind::kAdcRailLow:
          rp.force_adc_rail(on ? plant::ReelPlant::AdcRail::kLow : plant::ReelPlant::AdcRail::kNone);
          break;
        case FaultKind::kAdcRailHigh:
          rp.force_adc_rail(on ? plant::ReelPlant::AdcRail::kHigh : plant::ReelPlant::AdcRail::kNone);
          break;
        case FaultKind::kEncoderLoss:
          n.io.encoder_lost = on;
          break;
        case FaultKind::kReelSilent: {
          LinkFaults lf = n.port->faults();
          lf.tx_dead = on;
          n.port->set_faults(lf);
          break;
        }
        default:
          break;
      }
    } else if (is_can_fault(f.kind)) {
      FaultCanPort& p = *host_ports[static_cast<std::size_t>(f.bus)];
      LinkFaults lf = p.faults();
      if (f.kind == FaultKind::kCanDrop) lf.drop_probability = on ? f.rate : 0.0;
      if (f.kind == FaultKind::kCanCorrupt) lf.corrupt_probability = on ? f.rate : 0.0;
      if (f.kind == FaultKind::kCanDelay) lf.delay_us = on ? static_cast<std::uint32_t>(f.delay_ms * 1000.0) : 0U;
      p.set_faults(lf);
    }
    // vem-silent, wrench-spike and push-out act through foot_wrench() and the host.
  }

  [[nodiscard]] mech::Wrench foot_wrench(int k) const {
    mech::Wrench w = load_wrench(k);
    for (std::size_t i = 0; i < outcomes.size(); ++i) {
      const FaultSpec& f = outcomes[i].spec;
      if (!active_fault[i] || (f.platform != k)) continue;
      if (f.kind == FaultKind::kWrenchSpike) w(2) -= f.force_N;  // a stamp down, beyond the design set
      if (f.kind == FaultKind::kPushOut) w(1) += (k == 0 ? 1.0 : -1.0) * f.force_N;  // sideways, out of the box
    }
    return w;
  }

  void update_faults() {
    const double t = now_s();
    for (std::size_t i = 0; i < outcomes.size(); ++i) {
      FaultOutcome& o = outcomes[i];
      const FaultSpec& f = o.spec;
      if (!o.injected && t >= f.t_s) {
        o.injected = true;
        active_fault[i] = true;
        for (int b = 0; b < kBuses; ++b) {
          host_rejected_at_inject[static_cast<std::size_t>(b)] = host_rejected(b);
        }
        for (int r = 0; r < kReels; ++r) {
          fw_rejected_at_inject[static_cast<std::size_t>(r)] =
              reels[static_cast<std::size_t>(r)]->ctl->rx_stats().rejected();
        }
        apply_fault(o, true);
      } else if (active_fault[i] && (f.dur_s > 0.0) && (t >= f.t_s + f.dur_s)) {
        active_fault[i] = false;
        apply_fault(o, false);
      }
    }
  }

  // The reels a fault concerns: its reel, its bus's four, or its platform's eight.
  void targets(const FaultSpec& f, int& first, int& count) const {
    if (is_reel_fault(f.kind)) {
      first = f.reel;
      count = 1;
    } else if (is_can_fault(f.kind)) {
      first = (f.bus / 2) * 8 + (f.bus % 2) * 4;
      count = 4;
    } else if (f.platform >= 0) {
      first = f.platform * 8;
      count = 8;
    } else {
      first = 0;
      count = 16;
    }
  }

  // The frames the host has rejected on bus b so far: the static host's or the controller's link
  // (the other one does not exist).
  [[nodiscard]] std::uint32_t host_rejected(int b) const {
    const auto ub = static_cast<std::size_t>(b);
    return (cfg.host == HostKind::kStatic) ? hosts[ub]->rx_stats().rejected() : links[ub]->rx_stats().rejected();
  }

  // What the host has seen of reel r's trouble (empty: nothing).
  [[nodiscard]] std::string host_sees(int r) const {
    const int b = bus_of(r);
    const int k = r / 8;
    if (cfg.host == HostKind::kStatic) {
      const BusHost& h = *hosts[static_cast<std::size_t>(b)];
      const ReelView& v = h.reel((r % 8) % 4);
      if (v.age_cycles > 3U) return "status of reel " + std::to_string(r) + " stale";
      if (v.status.faults != 0U || latched(v.status.state)) {
        return "reel " + std::to_string(r) + " reports " + fault_bits(v.status.faults);
      }
      if (h.rx_stats().rejected() > host_rejected_at_inject[static_cast<std::size_t>(b)]) {
        return "rejected frames counted on bus " + std::to_string(b);
      }
      return {};
    }
    const control::ReelLink& l = *links[static_cast<std::size_t>(b)];
    const control::ReelFeedback& fb = l.reel(static_cast<std::uint8_t>(r % 8));
    const control::PlatformReport& pr = mc->output().platform[static_cast<std::size_t>(k)];
    if (pr.hazards_now != 0U) return "hazard " + hazard_names(pr.hazards_now) + " on platform " + std::to_string(k);
    if (fb.status_age > 3U && fb.status_age != control::kNeverSeen)
      return "status of reel " + std::to_string(r) + " stale";
    if (fb.status.faults != 0U || latched(fb.status.state)) {
      return "reel " + std::to_string(r) + " reports " + fault_bits(fb.status.faults);
    }
    if (l.rx_stats().rejected() > host_rejected_at_inject[static_cast<std::size_t>(b)]) {
      return "rejected frames counted on bus " + std::to_string(b);
    }
    return {};
  }

  static std::string hazard_names(std::uint16_t h) {
    static const char* const kNames[] = {"reel-fault", "reel-silent", "dkp",    "otd",      "vem-silent",
                                         "wrench",     "workspace",   "sensor", "operator", "sequence"};
    std::string out;
    for (unsigned i = 0; i < 10U; ++i) {
      if ((h & (1U << i)) != 0U) out += std::string(out.empty() ? "" : "+") + kNames[i];
    }
    return out;
  }

  [[nodiscard]] std::string stop_text(int k) const {
    if (cfg.host == HostKind::kStatic) {
      return stop[static_cast<std::size_t>(k)] ? "platform " + std::to_string(k) + " controlled stop (hold tau_min)"
                                               : std::string{};
    }
    const control::PlatformReport& pr = mc->output().platform[static_cast<std::size_t>(k)];
    if (pr.stop == control::StopPhase::kNone) return {};
    return "platform " + std::to_string(k) + " controlled stop (" + control::to_string(pr.stop) + ")";
  }

  void observe_faults() {
    const double t = now_s();
    for (auto& o : outcomes) {
      if (!o.injected) continue;
      int first = 0;
      int count = 0;
      targets(o.spec, first, count);
      if (o.fw_detect_s < 0.0) {
        for (int r = first; r < first + count; ++r) {
          const fw::ReelController& c = *reels[static_cast<std::size_t>(r)]->ctl;
          const bool rx_rej = is_can_fault(o.spec.kind) &&
                              (c.rx_stats().rejected() > fw_rejected_at_inject[static_cast<std::size_t>(r)]);
          if (c.faults() != 0U || fw::is_latched(c.state()) || rx_rej) {
            o.fw_detect_s = t - o.spec.t_s;
            o.fw_reaction = "reel " + std::to_string(r) + ": " + state_name(c.state()) +
                            (c.faults() != 0U ? " (" + fault_bits(c.faults()) + ")" : "") +
                            (rx_rej && c.faults() == 0U ? " (corrupted/stale frames rejected and counted, E2E)" : "");
            break;
          }
        }
      }
      if (o.host_detect_s < 0.0) {
        std::string why;
        for (int r = first; r < first + count && why.empty(); ++r) why = host_sees(r);
        if (!why.empty()) {
          o.host_detect_s = t - o.spec.t_s;
          o.host_reaction = why;
        }
      }
      if (!o.host_reaction.empty() && o.host_reaction.find("stop") == std::string::npos) {
        // Append the reaction once it follows the detection.
        const int k = (first / 8);
        if (stop_text(k).size() > 0U) o.host_reaction += "; " + stop_text(k);
      }
      for (int r = 0; r < kReels; ++r) {
        const double T = plant->tension_N(r / 8, r % 8);
        o.min_tension_N = std::min(o.min_tension_N, T);
        o.max_tension_N = std::max(o.max_tension_N, T);
        if (T < sum.tau_min_N || T > sum.tau_max_N) o.cables_within_limits = false;
        o.max_slack_s = std::max(o.max_slack_s, below_run_s[static_cast<std::size_t>(r)]);
      }
    }
  }

  // The static host's pose hold: DKP from the reported lengths (warm start), a PD toward the home
  // pose on top of the weight, OTD each cycle. It only keeps an otherwise open-loop platform from
  // drifting away on the reels' tracking errors (constant tensions are neutrally stable in pose).
  static constexpr double kHoldKp_N_m = 800.0;
  static constexpr double kHoldKd_N_s_m = 60.0;
  static constexpr double kHoldKp_Nm_rad = 30.0;
  static constexpr double kHoldKd_Nm_s_rad = 0.8;
  std::array<mech::Pose, 2> hold_est{};
  std::array<mech::Vec3, 2> hold_v{};
  std::array<mech::Vec3, 2> hold_w{};
  std::array<bool, 2> hold_have{false, false};

  void hold_pose() {
    for (int k = 0; k < 2; ++k) {
      const auto ku = static_cast<std::size_t>(k);
      const auto& pm = machine.platform[ku];
      mech::Lengths paid = mech::Lengths::Zero();
      mech::Lengths T = mech::Lengths::Zero();
      bool ok = true;
      for (int j = 0; j < 8; ++j) {
        const ReelView& v = hosts[uz(2 * k + j / 4)]->reel(j % 4);
        ok = ok && v.seen && v.status.state == static_cast<std::uint8_t>(protocol::ReelState::kActive);
        paid(j) = v.status.length_m;
        T(j) = static_cast<double>(v.status.tension_N);
      }
      if (!ok) {
        hold_have[ku] = false;
        continue;
      }
      const mech::DkpResult r = mech::dkp(pm, paid, hold_have[ku] ? hold_est[ku] : pm.home);
      // Inconsistent is a converged pose whose residual shows the cable stretch the homing
      // offset did not include (about 1 mm): good enough to hold a pose.
      if (r.status != mech::DkpStatus::Ok && r.status != mech::DkpStatus::Inconsistent) continue;
      if (hold_have[ku]) {
        // First-order filtered differences: the hold needs damping, not a clean twist.
        const mech::Vec3 v = (r.pose.p - hold_est[ku].p) / 1e-3;
        const mech::Vec3 w = mech::rotvec_log(r.pose.Q * hold_est[ku].Q.transpose()) / 1e-3;
        hold_v[ku] += 0.5 * (v - hold_v[ku]);
        hold_w[ku] += 0.5 * (w - hold_w[ku]);
      } else {
        hold_v[ku].setZero();
        hold_w[ku].setZero();
      }
      hold_est[ku] = r.pose;
      hold_have[ku] = true;
      mech::Kinematics kin;
      mech::ikp(pm, r.pose, kin);
      const mech::Vec3 cm = r.pose.p + r.pose.Q * pm.com_PF;
      mech::Wrench h = -mech::weight_wrench_cm(pm);
      h.head<3>() += kHoldKp_N_m * (pm.home.p - r.pose.p) - kHoldKd_N_s_m * hold_v[ku];
      h.tail<3>() +=
          kHoldKp_Nm_rad * mech::rotvec_log(pm.home.Q * r.pose.Q.transpose()) - kHoldKd_Nm_s_rad * hold_w[ku];
      h -= mech::shift_wrench(cfg.foot_wrench_G[ku], r.pose.p, cm);
      mech::OtdProblem prob;
      prob.W = kin.W_cm;
      prob.h = h;
      prob.tau_min.setConstant(machine.tension_min_N + 40.0);
      prob.tau_max.setConstant(machine.tension_max_N - 100.0);
      prob.scale_from_ref = true;
      prob.h_ref = -mech::weight_wrench_cm(pm);
      const mech::OtdResult res = mech::solve_otd(prob);
      if (res.status == mech::OtdStatus::Ok || res.status == mech::OtdStatus::Scaled) setpoints[ku] = res.tau;
    }
  }

  void host_cycle() {
    const auto t0 = std::chrono::steady_clock::now();
    for (auto& h : hosts) h->receive();
    // The minimal host reaction: a platform with a reel in fault, latched or silent for more than
    // 5 cycles goes to a controlled stop (its reels hold tau_min, then brake on their own).
    for (int k = 0; k < 2; ++k) {
      if (stop[static_cast<std::size_t>(k)]) continue;
      for (int r = k * 8; r < k * 8 + 8; ++r) {
        const BusHost& h = *hosts[static_cast<std::size_t>(bus_of(r))];
        if (!h.all_active_once()) continue;
        const ReelView& v = h.reel((r % 8) % 4);
        if (v.status.faults != 0U || latched(v.status.state) || v.age_cycles > 5U) {
          stop[static_cast<std::size_t>(k)] = true;
          stop_since_s[static_cast<std::size_t>(k)] = now_s();
        }
      }
    }
    hold_pose();
    for (int b = 0; b < kBuses; ++b) {
      const int k = b / 2;
      std::array<float, kReelsPerBus> sp{};
      for (int i = 0; i < kReelsPerBus; ++i) {
        sp[static_cast<std::size_t>(i)] =
            static_cast<float>(setpoints[static_cast<std::size_t>(k)](ix((b % 2) * 4 + i)));
      }
      hosts[static_cast<std::size_t>(b)]->send(sp, stop[static_cast<std::size_t>(k)]);
    }
    const auto t1 = std::chrono::steady_clock::now();
    if (host_us.size() < host_us.capacity()) {
      host_us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    }
    sum.time_host_s += seconds(t0, t1);
  }

  void record() {
    bool all = true;
    if (cfg.host == HostKind::kStatic) {
      for (const auto& h : hosts) all = all && h->all_active_once();
    } else {
      all = t_active_s >= 0.0 && fixture_release <= 0.0;
    }
    if (all && t_running_s < 0.0) t_running_s = now_s();
    const bool running = t_running_s >= 0.0 && now_s() >= t_running_s + cfg.stats_from_s;
    for (int r = 0; r < kReels; ++r) {
      const double T = plant->tension_N(r / 8, r % 8);
      sum.tension_hash = fnv1a(sum.tension_hash, &T, sizeof(T));
      if (!running) continue;
      CableStats& c = sum.cables[static_cast<std::size_t>(r)];
      c.min_N = std::min(c.min_N, T);
      c.max_N = std::max(c.max_N, T);
      double& run = below_run_s[static_cast<std::size_t>(r)];
      if (T < sum.tau_min_N) {
        c.below_min_s += 1e-3;
        run += 1e-3;
      } else {
        run = 0.0;
      }
      if (T <= 0.0) c.slack_s += 1e-3;
      if (T > sum.tau_max_N) c.above_max_s += 1e-3;
      const fw::ReelController& ctl = *reels[static_cast<std::size_t>(r)]->ctl;
      if (ctl.state() == protocol::ReelState::kActive) {
        const double e = T - static_cast<double>(ctl.snapshot().command_N);
        c.err_sq_sum += e * e;
        c.err_n += 1.0;
      }
    }
    if (running) {
      for (int k = 0; k < 2; ++k) {
        const auto& pm = machine.platform[static_cast<std::size_t>(k)];
        const double e = (plant->state(k).p - pm.home.p).norm();
        sum.max_pose_error_m[static_cast<std::size_t>(k)] =
            std::max(sum.max_pose_error_m[static_cast<std::size_t>(k)], e);
      }
    }
    if (cfg.trace_every_ms > 0 && (cycles % static_cast<std::uint64_t>(cfg.trace_every_ms)) == 0U &&
        trace.size() < trace.capacity()) {
      TraceRow row{};
      row.t_s = now_s();
      for (int r = 0; r < kReels; ++r) {
        row.tension_N[static_cast<std::size_t>(r)] = static_cast<float>(plant->tension_N(r / 8, r % 8));
        row.command_N[static_cast<std::size_t>(r)] = reels[static_cast<std::size_t>(r)]->ctl->snapshot().command_N;
      }
      for (int k = 0; k < 2; ++k) {
        const auto ku = static_cast<std::size_t>(k);
        for (int a = 0; a < 3; ++a) {
          const std::size_t i = uz(k * 3 + a);
          row.p_m[i] = static_cast<float>(plant->state(k).p(a));
          row.p_d_m[i] = walking ? static_cast<float>(wout.foot[ku].desired.p(a)) : row.p_m[i];
          row.force_N[i] = static_cast<float>(applied[ku](a));
          row.h_r_N[i] = mc ? static_cast<float>(mc->platform(k).output().h_r_G(a)) : 0.0F;
        }
        row.stance[ku] = (walking && wout.foot[ku].stance) ? 1.0F : 0.0F;
        if (mc) {
          const haptics::FootCycleOutput& fo = mc->platform(k).haptics().output();
          for (std::size_t i = 0; i < 8U; ++i) {
            const bool in = static_cast<int>(i) < fo.fop.count;
            row.gamma_r_N[ku][i] = in ? static_cast<float>(fo.hdr.gamma_r_PF[i].norm()) : 0.0F;
            row.gamma_a_N[ku][i] = in ? static_cast<float>(fo.fop.gamma_a_PF[i].norm()) : 0.0F;
            row.cone_cos[ku][i] = in ? static_cast<float>(fo.fop.cone_cos[i]) : 1.0F;
            row.gamma_f_N[ku][i] = in ? static_cast<float>(fo.hdr.gamma_f_PF[i].norm()) : 0.0F;
          }
        }
      }
      for (int a = 0; a < 3; ++a) row.avatar_m[static_cast<std::size_t>(a)] = static_cast<float>(wout.hip_world(a));
      trace.push_back(row);
    }
  }

  // The homing fixture (sil.hpp) and the walker's view of a platform, for platform k.
  [[nodiscard]] mech::Wrench fixture_wrench(int k) const {
    return homing_fixture_wrench(machine.platform[static_cast<std::size_t>(k)], plant->state(k));
  }

  [[nodiscard]] sim::PlatformKinematics truth(int k) const {
    return platform_truth(machine.platform[static_cast<std::size_t>(k)], plant->state(k));
  }

  // world_from_lab for the scene: the washout's belt, with the lab height of the ground.
  [[nodiscard]] Eigen::Isometry3d world_from_lab() const {
    return mc ? Eigen::Isometry3d(mc->world_from_lab() * scene_from_world) : scene_from_world;
  }

  // Ground height of the scene at lab (x, y), in the lab; NaN where there is none.
  [[nodiscard]] double ground_lab_z(double x, double y) const {
    if (!vem) return std::numeric_limits<double>::quiet_NaN();
    const Eigen::Isometry3d wfl = world_from_lab();
    const mech::Vec3 w = wfl * mech::Vec3(x, y, 0.0);
    vem::GroundHit hit;
    if (!vem->ground(w.x(), w.y(), hit)) return std::numeric_limits<double>::quiet_NaN();
    return (wfl.inverse() * mech::Vec3(w.x(), w.y(), hit.z_m)).z();
  }

  void vem_step() {
    if (!vem || now_s() + 1e-9 < next_vem_s) return;
    next_vem_s += static_cast<double>(vem->period_ns()) * 1e-9;
    std::array<Eigen::Isometry3d, 2> lab_from_PF;
    for (int k = 0; k < 2; ++k) {
      // The VEM is told the host's pose estimate once the host tracks, the fixture pose before.
      mech::Pose pose = machine.platform[static_cast<std::size_t>(k)].home;
      if (mc && t_active_s >= 0.0) pose = mc->platform(k).output().pose;
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.linear() = pose.Q;
      T.translation() = pose.p;
      lab_from_PF[static_cast<std::size_t>(k)] = T;
    }
    const auto now_ns = static_cast<std::int64_t>(std::llround(now_s() * 1e9));
    const vem::VemOutput& o = vem->step(now_ns, lab_from_PF, world_from_lab());
    for (std::size_t f = 0; f < 2; ++f) {
      if (!o.send[f] || silent_vem()) continue;
      ++sum.loop.vem_samples;
      if (set_count[f] == kSetQueue) continue;  // cannot happen at 200 Hz and ms latencies
      set_q[f][(set_head[f] + set_count[f]) % kSetQueue] = PendingSet{now_s() + cfg.vem_latency_s, o.set[f]};
      ++set_count[f];
    }
  }

  [[nodiscard]] bool silent_vem() const {
    for (std::size_t i = 0; i < outcomes.size(); ++i) {
      if (active_fault[i] && outcomes[i].spec.kind == FaultKind::kVemSilent) return true;
    }
    return false;
  }

  void walker_step() {
    if (!walker || t_active_s < 0.0 || now_s() < t_active_s + cfg.walk_from_s) return;
    if (!walking) {
      walking = true;
      walk_t0_s = now_s();
    }
    std::array<sim::PlatformKinematics, 2> pk{truth(0), truth(1)};
    const sim::TerrainHeight terrain = [this](double x, double y) {
      vem::GroundHit hit;
      return vem && vem->ground(x, y, hit) ? hit.z_m : 0.0;
    };
    wout = walker->step(now_s() - walk_t0_s, pk, world_from_lab(), terrain, 1e-3);
  }

  [[nodiscard]] mech::Wrench load_wrench(int k) const {
    mech::Wrench w = mech::Wrench::Zero();
    const double t0 = (cfg.host == HostKind::kController) ? t_active_s : 0.0;
    if (t0 >= 0.0 && now_s() >= t0 + cfg.foot_wrench_from_s) {
      const double ramp = cfg.foot_wrench_ramp_s > 0.0
                              ? std::min(1.0, (now_s() - t0 - cfg.foot_wrench_from_s) / cfg.foot_wrench_ramp_s)
                              : 1.0;
      w = ramp * cfg.foot_wrench_G[static_cast<std::size_t>(k)];
    }
    if (walking) w += wout.foot[static_cast<std::size_t>(k)].wrench_G;
    return w;
  }

  void controller_cycle() {
    std::array<const haptics::ContactSet*, 2> sets{nullptr, nullptr};
    for (std::size_t f = 0; f < 2; ++f) {
      // Hand over the newest set whose latency has passed (older ones are superseded).
      while (set_count[f] > 0U && set_q[f][set_head[f]].due_s <= now_s() + 1e-9) {
        handed[f] = set_q[f][set_head[f]].set;
        sets[f] = &handed[f];
        set_head[f] = (set_head[f] + 1U) % kSetQueue;
        --set_count[f];
      }
    }
    const control::MachineOutputs& out = mc->step(now_s(), 1e-3, sets);
    if (out.state == control::HostState::kReady && t_active_s < 0.0) (void)mc->arm();
    if (out.state == control::HostState::kArmed) (void)mc->activate();
    if (out.state == control::HostState::kActive && t_active_s < 0.0) t_active_s = now_s();
  }

  struct StairLevel {
    double top_z{0.0};
    mech::Vec3 lo{mech::Vec3::Zero()};
    mech::Vec3 hi{mech::Vec3::Zero()};
    bool reached{false};
  };
  std::vector<StairLevel> stair_levels;

  void record_loop() {
    LoopFigures& L = sum.loop;
    const control::MachineOutputs& out = mc->output();
    if (t_active_s < 0.0 || fixture_release > 0.0) return;
    if (walking) walk_still_active = walk_still_active && out.state == control::HostState::kActive;
    bool switched = false;
    for (int k = 0; k < 2; ++k) {
      const auto ku = static_cast<std::size_t>(k);
      const control::PlatformOutputs& po = mc->platform(k).output();
      const sim::PlatformState& st = plant->state(k);
      L.pose_est_error_max_m[ku] = std::max(L.pose_est_error_max_m[ku], (po.pose.p - st.p).norm());
      if (po.tau_fresh) L.min_otd_margin_N = std::min(L.min_otd_margin_N, po.otd_margin_N);
      if ((po.flags & control::kFlagOtdScaled) != 0U) ++L.otd_scaled_cycles;
      if ((po.flags & control::kFlagOtdInfeasible) != 0U) ++L.otd_infeasible_cycles;
      since_switch[ku] = po.classes != last_classes[ku] ? 0 : std::min(since_switch[ku] + 1, 1000000);
      switched = switched || since_switch[ku] == 0;
      last_classes[ku] = po.classes;
      // Wrench tracking: what the OTD asked of the cables against what they give (truth).
      const mech::Wrench e = po.h_used_cm_G - plant->cable_wrench_cm(k);
      wrench_sq[ku] += e.head<3>().squaredNorm();
      const double f = applied[ku].head<3>().norm();
      // Penetration of the foot box into the scene's ground (flat under the foot's centre).
      if (vem) {
        const auto& pm = machine.platform[ku];
        double zmin = 1e300;
        for (int c = 0; c < 4; ++c) {
          const mech::Vec3 corner(((c & 1) != 0) ? pm.foot_PF.hi.x() : pm.foot_PF.lo.x(),
                                  ((c & 2) != 0) ? pm.foot_PF.hi.y() : pm.foot_PF.lo.y(), pm.foot_PF.lo.z());
          zmin = std::min(zmin, (st.p + st.Q * corner).z());
        }
        const double g = ground_lab_z(st.p.x(), st.p.y());
        const double pen = std::isfinite(g) ? g - zmin : 0.0;
        if (pen > 0.0) {
          L.max_penetration_m[ku] = std::max(L.max_penetration_m[ku], pen);
          pen_sum[ku] += pen;
          pen_n[ku] += 1.0;
          L.max_contact_force_N[ku] = std::max(L.max_contact_force_N[ku], f);
        }
      }
      if (walking) {
        const sim::FootOutput& fo = wout.foot[ku];
        const double tr = walker->config().transition_s;
        if (walk_still_active && !fo.stance && fo.phase_since_s > tr && fo.phase_since_s < fo.phase_duration_s - tr) {
          swing_sq[ku] += f * f;
          swing_n[ku] += 1.0;
        }
        if (fo.stance) {
          const mech::Vec3 w = world_from_lab() * st.p;
          for (auto& lv : stair_levels) {
            if (w.x() >= lv.lo.x() && w.x() <= lv.hi.x() && w.y() >= lv.lo.y() && w.y() <= lv.hi.y() &&
                std::fabs(w.z() - lv.top_z) < 0.03) {
              lv.reached = true;
            }
          }
          L.max_avatar_z_m = std::max(L.max_avatar_z_m, w.z());
        }
      }
    }
    wrench_n += 1.0;
    if (walking) {
      for (int a = 0; a < 2; ++a) {
        walker_sum[a] += 0.5 * (plant->state(0).p(a) + plant->state(1).p(a));
      }
      walker_n += 1.0;
      if (L.walk_time_s == 0.0) avatar0 = wout.hip_world;
      L.walk_time_s = now_s() - walk_t0_s;
      L.avatar_advance_m = wout.hip_world.x() - avatar0.x();
      if (walk_still_active) {
        L.walk_active_s = L.walk_time_s;
        L.avatar_advance_active_m = L.avatar_advance_m;
      }
    }
    if (switched) ++L.class_switches;
    for (int k = 0; k < 2; ++k) {
      const auto ku = static_cast<std::size_t>(k);
      const control::PlatformReport& pr = out.platform[ku];
      if (!pr.setpoints_sent || pr.mode != protocol::SetpointMode::kTrack) {
        have_last_sp = false;
        continue;
      }
      if (have_last_sp) {
        int cable = 0;
        const double step = (pr.setpoints_N - last_sp[ku]).cwiseAbs().maxCoeff(&cable);
        if (step > L.max_setpoint_step_N) {
          L.max_setpoint_step_N = step;
          L.max_setpoint_step_t_s = now_s();
          L.max_setpoint_step_reel = 8 * k + cable;
        }
        if (since_switch[ku] == 0 && step > L.max_switch_setpoint_step_N) {
          L.max_switch_setpoint_step_N = step;
          L.max_switch_setpoint_step_t_s = now_s();
          L.max_switch_setpoint_step_reel = 8 * k + cable;
        }
        if (since_switch[ku] <= kSwitchWindowCycles && step > L.max_switch_window_step_N) {
          L.max_switch_window_step_N = step;
          L.max_switch_window_step_t_s = now_s();
          L.max_switch_window_step_reel = 8 * k + cable;
        }
      }
      last_sp[ku] = pr.setpoints_N;
    }
    have_last_sp = out.platform[0].setpoints_sent && out.platform[1].setpoints_sent;
  }

  void finish_loop() {
    LoopFigures& L = sum.loop;
    if (!mc) {
      L.host_state = "static";
      return;
    }
    L.host_state = control::to_string(mc->state());
    L.hazards_left = mc->output().platform[0].hazards;
    L.hazards_right = mc->output().platform[1].hazards;
    L.t_active_s = t_active_s;
    for (int k = 0; k < 2; ++k) {
      const auto ku = static_cast<std::size_t>(k);
      L.mean_penetration_m[ku] = pen_n[ku] > 0.0 ? pen_sum[ku] / pen_n[ku] : 0.0;
      L.swing_h_a_rms_N[ku] = swing_n[ku] > 0.0 ? std::sqrt(swing_sq[ku] / swing_n[ku]) : 0.0;
      L.wrench_err_rms_N[ku] = wrench_n > 0.0 ? std::sqrt(wrench_sq[ku] / wrench_n) : 0.0;
      L.walker_mean_xy_m[ku] = walker_n > 0.0 ? walker_sum[ku] / walker_n : 0.0;
    }
    if (walker) L.gait_speed_m_s = walker->gait().speed_m_s();
    L.avatar_speed_m_s = L.walk_active_s > 0.0 ? L.avatar_advance_active_m / L.walk_active_s : 0.0;
    L.stairs_climbed = 0;
    for (const auto& lv : stair_levels) L.stairs_climbed += lv.reached ? 1 : 0;
    if (L.min_otd_margin_N > 1e299) L.min_otd_margin_N = 0.0;
  }

  void step_ms() {
    update_faults();
    if (cfg.host == HostKind::kStatic) {
      // The homing fixture of the static host: until it has sent the homing command, each
      // platform is held at its home pose with its cables straight at the plant's preset tension
      // (the brakes hold the reels), so the length offsets it sends are those of the true pose.
      if (hosts[0]->cycle() <= BusHost::kHomeCycle) {
        for (int k = 0; k < 2; ++k) {
          plant->reset(k, machine.platform[static_cast<std::size_t>(k)].home, kFixtureTension_N);
        }
      }
    } else {
      if (t_active_s >= 0.0) fixture_release = std::max(0.0, 1.0 - (now_s() - t_active_s) / kHomingFixtureRamp_s);
      const auto a = Clock::now();
      vem_step();
      const auto b = Clock::now();
      walker_step();
      sum.time_vem_s += seconds(a, b);
      sum.time_walker_s += seconds(b, Clock::now());
    }
    for (int s = 0; s < substeps; ++s) {
      clock.t_us += step_us;
      if ((clock.t_us % cfg.fw_period_us) == 0U) {
        const auto a = Clock::now();
        for (auto& n : reels) {
          n->ctl->poll();
          n->io.apply();
        }
        sum.time_firmware_s += seconds(a, Clock::now());
      }
      for (auto& p : host_ports) p->pump();
      for (auto& n : reels) n->port->pump();
      for (int k = 0; k < 2; ++k) {
        const auto ku = static_cast<std::size_t>(k);
        const mech::Wrench w = foot_wrench(k);
        fixture[ku].setZero();
        if (fixture_release > 0.0 && cfg.host == HostKind::kController)
          fixture[ku] = fixture_release * fixture_wrench(k);
        applied[ku] = w;
        plant->set_foot_wrench(k, w + fixture[ku]);
      }
      const auto a = Clock::now();
      plant->step();
      sum.time_plant_s += seconds(a, Clock::now());
    }
    ++cycles;
    const auto ts = Clock::now();
    // The sensor nodes sample at 1 kHz: F/T on each platform's first bus, the IMU on its second.
    for (int k = 0; k < 2; ++k) {
      // The fixture holds the plate, not the foot: the F/T sensor does not feel it.
      const auto& pm = machine.platform[static_cast<std::size_t>(k)];
      const mech::Mat3 R_sg = (plant->state(k).Q * pm.ft_rot_PF).transpose();
      mech::Wrench w = plant->ft_wrench_sensor(k);
      w.head<3>() -= R_sg * fixture[static_cast<std::size_t>(k)].head<3>();
      w.tail<3>() -= R_sg * fixture[static_cast<std::size_t>(k)].tail<3>();
      sensors[uz(2 * k)]->send_ft({w(0), w(1), w(2), w(3), w(4), w(5)});
      const sim::ImuSample im = plant->imu(k);
      sensors[uz(2 * k + 1)]->send_imu(
          {im.specific_force_mps2(0), im.specific_force_mps2(1), im.specific_force_mps2(2)},
          {im.rate_radps(0), im.rate_radps(1), im.rate_radps(2)});
    }
    sum.time_sensors_s += seconds(ts, Clock::now());
    if (cfg.host == HostKind::kStatic) {
      host_cycle();
    } else {
      const auto t0 = std::chrono::steady_clock::now();
      controller_cycle();
      const auto t1 = std::chrono::steady_clock::now();
      if (host_us.size() < host_us.capacity()) {
        host_us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
      }
      sum.time_host_s += seconds(t0, t1);
      record_loop();
    }
    record();
    observe_faults();
  }
};

Sil::Sil(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
mech::Wrench homing_fixture_wrench(const mech::PlatformModel& pm, const sim::PlatformState& st) {
  constexpr double kK_N_m = 1.0e6;
  constexpr double kD_N_s_m = 3500.0;
  constexpr double kK_Nm_rad = 2.0e3;
  constexpr double kD_Nm_s_rad = 20.0;
  const mech::Vec3 v = platform_truth(pm, st).v_G;
  mech::Wrench w;
  w.head<3>() = kK_N_m * (pm.home.p - st.p) - kD_N_s_m * v;
  w.tail<3>() = kK_Nm_rad * mech::rotvec_log(pm.home.Q * st.Q.transpose()) - kD_Nm_s_rad * st.w;
  return w;
}

sim::PlatformKinematics platform_truth(const mech::PlatformModel& pm, const sim::PlatformState& st) {
  sim::PlatformKinematics pk;
  pk.pose = mech::Pose{st.p, st.Q};
  pk.v_G = st.v_cm + st.w.cross(st.p - (st.p + st.Q * pm.com_PF));
  pk.w_G = st.w;
  return pk;
}

std::optional<sim::GaitSource> make_gait_source(GaitKind kind, const std::string& file, double speed_m_s,
                                                double cadence_steps_min, double body_mass_kg, std::string& error) {
  if (kind == GaitKind::kFile) {
    sim::GaitFileOptions go;
    go.path = file;
    go.convert.target_mass_kg = body_mass_kg;
    return sim::GaitSource::from_file(go, error);
  }
  sim::ParametricGaitParams pp;
  pp.speed_m_s = speed_m_s;
  pp.cadence_steps_min = cadence_steps_min;
  pp.body_mass_kg = body_mass_kg;
  return sim::GaitSource::parametric(pp, error);
}

Sil::~Sil() = default;

std::unique_ptr<Sil> Sil::create(const SilConfig& cfg, std::string& error) {
  auto im = std::make_unique<Impl>();
  im->cfg = cfg;
  const std::string path = cfg.machine_file.empty() ? mech::default_config_path() : cfg.machine_file;
  error = mech::load_machine_file(path, im->machine);
  if (!error.empty()) return nullptr;
  if (!(cfg.duration_s > 0.0) || !std::isfinite(cfg.duration_s)) {
    error = "sil: duration_s must be > 0";
    return nullptr;
  }
  if (!(cfg.plant_step_s > 0.0) || cfg.plant_step_s > 1.0e-4 + 1e-12) {
    error = "sil: plant_step_s must be in (0, 1e-4] (the plant runs at >= 10 kHz)";
    return nullptr;
  }
  im->step_us = static_cast<std::uint32_t>(std::lround(cfg.plant_step_s * 1e6));
  if (im->step_us == 0U || (1000U % im->step_us) != 0U) {
    error = "sil: plant_step_s must divide 1 ms in whole microseconds";
    return nullptr;
  }
  if (cfg.fw_period_us == 0U || (cfg.fw_period_us % im->step_us) != 0U || (1000U % cfg.fw_period_us) != 0U) {
    error = "sil: fw_period_us must be a multiple of the plant step and divide 1000 us";
    return nullptr;
  }
  im->substeps = static_cast<int>(1000U / im->step_us);
  sim::PlantOptions po;
  po.step_s = cfg.plant_step_s;
  po.seed = cfg.seed;
  po.sensor_noise = cfg.sensor_noise;
  po.reel_friction = cfg.reel_friction;
  im->plant = std::make_unique<sim::MachinePlant>(im->machine, po);
  im->sum.tau_min_N = im->machine.tension_min_N;
  im->sum.tau_max_N = im->machine.tension_max_N;
  im->clock.t_us = 0U;

  const std::string tag = "sil" + std::to_string(g_instance.fetch_add(1U)) + "-";
  for (int b = 0; b < kBuses; ++b) {
    const std::string bus = "mem:" + tag + "p" + std::to_string(b / 2) + "b" + std::to_string(b % 2);
    for (int i = 0; i < kReelsPerBus; ++i) {
      const int node = (b % 2) * 4 + i;
      const int k = b / 2;
      const int r = k * 8 + node;
      auto n = std::make_unique<ReelNode>(im->plant->reel(k, node), cfg.fw_period_us);
      can::OpenResult o = can::open_port(bus);
      if (!o.port) {
        error = "sil: " + o.error;
        return nullptr;
      }
      n->port =
          std::make_unique<FaultCanPort>(std::move(o.port), im->clock, cfg.seed * 131U + static_cast<std::uint64_t>(r));
      fw::ParamStore ps(n->storage, fw::kReelParamsVersion);
      fw::ReelParams p{};
      p.control = fw::default_control_params(1.0e6F / static_cast<float>(cfg.fw_period_us));
      if (std::isfinite(cfg.reel_ff_friction_gain))
        p.control.ff_friction_gain = static_cast<float>(cfg.reel_ff_friction_gain);
      if (std::isfinite(cfg.reel_ff_inertia_gain))
        p.control.ff_inertia_gain = static_cast<float>(cfg.reel_ff_inertia_gain);
      p.safety.tension_min_N = static_cast<float>(im->machine.tension_min_N);
      p.safety.tension_max_N = static_cast<float>(im->machine.tension_max_N);
      p.pretension_N = static_cast<float>(im->machine.tension_min_N);
      (void)ps.save(reinterpret_cast<const std::uint8_t*>(&p), sizeof(p));
      n->hal = std::make_unique<fw::hal::Hal>(
          fw::hal::Hal{im->clock, *n->port, n->io, n->io, n->io, n->wd, n->storage, n->reset, n->estop, n->facts});
      // Each core draws its boot epoch from the run's seed, as a board draws it at boot.
      const auto epoch =
          static_cast<std::uint16_t>(0x1000U + (cfg.seed * 977U + static_cast<std::uint64_t>(r) * 31U) % 0xE000U);
      n->ctl = std::make_unique<fw::ReelController>(
          *n->hal, fw::ReelIdentity{static_cast<std::uint8_t>(node), static_cast<std::uint8_t>(k), epoch});
      im->reels[static_cast<std::size_t>(r)] = std::move(n);
    }
    can::OpenResult ho = can::open_port(bus);
    can::OpenResult so = can::open_port(bus);
    if (!ho.port || !so.port) {
      error = "sil: " + (ho.port ? so.error : ho.error);
      return nullptr;
    }
    im->host_ports[static_cast<std::size_t>(b)] =
        std::make_unique<FaultCanPort>(std::move(ho.port), im->clock, cfg.seed * 7919U + static_cast<std::uint64_t>(b));
    im->sensor_ports[static_cast<std::size_t>(b)] = std::move(so.port);
    const int k = b / 2;
    const auto& pm = im->machine.platform[static_cast<std::size_t>(k)];
    mech::Kinematics kin;
    mech::ikp(pm, pm.home, kin);
    std::array<double, kReelsPerBus> home_m{};
    for (int i = 0; i < kReelsPerBus; ++i) {
      home_m[static_cast<std::size_t>(i)] = kin.rho_m(ix((b % 2) * 4 + i));
    }
    if (cfg.host == HostKind::kStatic) {
      im->hosts[static_cast<std::size_t>(b)] = std::make_unique<BusHost>(
          *im->host_ports[static_cast<std::size_t>(b)], (b % 2) * 4, home_m, static_cast<std::uint16_t>(0xB000 + b));
    } else {
      control::ReelLinkConfig lc;
      lc.platform = static_cast<std::uint8_t>(k);
      lc.first_node = static_cast<std::uint8_t>((b % 2) * 4);
      lc.reel_count = 4;
      lc.ft_node = (b % 2) == 0;
      lc.imu_node = (b % 2) == 1;
      lc.epoch = static_cast<std::uint16_t>(0xB000 + b);
      im->links[static_cast<std::size_t>(b)] =
          std::make_unique<control::ReelLink>(*im->host_ports[static_cast<std::size_t>(b)], lc);
    }
    im->sensors[static_cast<std::size_t>(b)] = std::make_unique<SensorNode>(
        *im->sensor_ports[static_cast<std::size_t>(b)], (b % 2 == 0) ? protocol::kFtNode : protocol::kImuNode,
        static_cast<std::uint8_t>(k), static_cast<std::uint16_t>(0x5E00 + b));
  }
  for (auto& n : im->reels) n->ctl->init();
  im->compute_static_setpoints();
  if (cfg.host == HostKind::kController) {
    control::MachineControllerConfig mcc = cfg.controller;
    if (cfg.match_reel_bandwidth) {
      control::match_reel_bandwidth(mcc.platform,
                                    fw::tension_bandwidth_rad_s(1.0e6F / static_cast<float>(cfg.fw_period_us)));
    }
    im->mc = std::make_unique<control::MachineController>(
        im->machine,
        std::array<control::ReelLink*, 4>{im->links[0].get(), im->links[1].get(), im->links[2].get(),
                                          im->links[3].get()},
        mcc);
  }
  if (!cfg.scene_file.empty()) {
    auto scene = vem::load_scene(cfg.scene_file, error);
    if (!scene) return nullptr;
    vem::VemConfig vc;
    vc.contact_margin_m = cfg.vem_contact_margin_m;
    for (int k = 0; k < 2; ++k) {
      const auto& pm = im->machine.platform[static_cast<std::size_t>(k)];
      vc.foot[static_cast<std::size_t>(k)] = vem::FootBox{pm.foot_PF.lo, pm.foot_PF.hi};
    }
    im->vem = std::make_unique<vem::Vem>(*scene, vc);
    // The lab height of the virtual ground: the left foot's sole at home stands on the scene's
    // ground under it (so the walk starts on the floor, and the mat test on the mat).
    const auto& home = im->machine.platform[0].home;
    vem::GroundHit hit;
    const double gz = im->vem->ground(home.p.x(), home.p.y(), hit) ? hit.z_m : 0.0;
    im->scene_from_world.translation() = mech::Vec3(0.0, 0.0, gz - home.p.z());
    for (const auto& obj : scene->objects) {
      if (obj.kind != vem::ObjectKind::kStairs) continue;
      for (const auto& bx : obj.boxes) {
        Impl::StairLevel lv;
        lv.top_z = bx.centre_G.z() + 0.5 * bx.size_m.z();
        lv.lo = bx.centre_G - 0.5 * bx.size_m;
        lv.hi = bx.centre_G + 0.5 * bx.size_m;
        bool merged = false;
        for (auto& other : im->stair_levels) {
          if (std::fabs(other.top_z - lv.top_z) < 1e-6) {
            other.lo = other.lo.cwiseMin(lv.lo);
            other.hi = other.hi.cwiseMax(lv.hi);
            merged = true;
          }
        }
        if (!merged) im->stair_levels.push_back(lv);
      }
    }
  }
  if (cfg.gait != GaitKind::kNone) {
    if (cfg.host != HostKind::kController) {
      error = "sil: the walker needs the controller host";
      return nullptr;
    }
    std::optional<sim::GaitSource> gs = make_gait_source(cfg.gait, cfg.gait_file, cfg.gait_speed_m_s,
                                                         cfg.gait_cadence_steps_min, cfg.body_mass_kg, error);
    if (!gs) {
      error = "sil: gait: " + error;
      return nullptr;
    }
    im->walker = std::make_unique<sim::Walker>(sim::WalkerConfig::from_machine(im->machine), std::move(*gs));
  }
  for (const FaultSpec& f : cfg.faults) {
    FaultOutcome o{};
    o.spec = f;
    im->outcomes.push_back(o);
  }
  im->active_fault.assign(im->outcomes.size(), false);
  const auto n_ms = static_cast<std::size_t>(std::ceil(cfg.duration_s * 1000.0)) + 1U;
  im->host_us.reserve(n_ms);
  if (cfg.trace_every_ms > 0) im->trace.reserve(n_ms / static_cast<std::size_t>(cfg.trace_every_ms) + 1U);
  im->sum.tension_hash = 0xCBF29CE484222325ULL;
  return std::unique_ptr<Sil>(new Sil(std::move(im)));
}

void Sil::step_ms() {
  impl_->step_ms();
}

void Sil::run(void (*progress)(double, void*), void* user) {
  const auto n = static_cast<std::uint64_t>(std::llround(impl_->cfg.duration_s * 1000.0));
  const auto t0 = std::chrono::steady_clock::now();
  while (impl_->cycles < n) {
    impl_->step_ms();
    if (progress != nullptr && (impl_->cycles % 100U) == 0U) {
      progress(static_cast<double>(impl_->cycles) / static_cast<double>(n), user);
    }
  }
  impl_->sum.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double Sil::time_s() const {
  return impl_->now_s();
}
const control::MachineController* Sil::controller() const {
  return impl_->mc.get();
}
const sim::WalkerOutput* Sil::walker_output() const {
  return impl_->walking ? &impl_->wout : nullptr;
}
void Sil::operator_stop() {
  if (impl_->mc) impl_->mc->stop();
}
std::string Sil::host_state() const {
  return impl_->mc ? std::string(control::to_string(impl_->mc->state())) : std::string("static");
}
sim::MachinePlant& Sil::plant() {
  return *impl_->plant;
}
const fw::ReelController& Sil::reel(int i) const {
  return *impl_->reels[static_cast<std::size_t>(i)]->ctl;
}
const mech::Machine& Sil::machine() const {
  return impl_->machine;
}
const std::vector<TraceRow>& Sil::trace() const {
  return impl_->trace;
}

const SilSummary& Sil::summary() {
  Impl& im = *impl_;
  SilSummary& s = im.sum;
  s.sim_time_s = im.now_s();
  s.min_tension_N = 1e300;
  s.max_tension_N = -1e300;
  s.all_within_limits = true;
  s.worst_rms_error_N = 0.0;
  s.worst_rms_cable = -1;
  double sq = 0.0;
  double n = 0.0;
  for (int r = 0; r < kReels; ++r) {
    const CableStats& c = s.cables[static_cast<std::size_t>(r)];
    s.min_tension_N = std::min(s.min_tension_N, c.min_N);
    s.max_tension_N = std::max(s.max_tension_N, c.max_N);
    if (c.below_min_s > 0.0 || c.above_max_s > 0.0) s.all_within_limits = false;
    if (c.rms_error_N() > s.worst_rms_error_N) {
      s.worst_rms_error_N = c.rms_error_N();
      s.worst_rms_cable = r;
    }
    sq += c.err_sq_sum;
    n += c.err_n;
  }
  s.rms_error_all_N = (n > 0.0) ? std::sqrt(sq / n) : 0.0;
  for (int k = 0; k < 2; ++k) s.final_p_m[static_cast<std::size_t>(k)] = im.plant->state(k).p;
  std::vector<double> h = im.host_us;
  if (!h.empty()) {
    std::sort(h.begin(), h.end());
    s.host_cycle_p50_us = h[h.size() / 2];
    s.host_cycle_p99_us = h[std::min(h.size() - 1, (h.size() * 99) / 100)];
    s.host_cycle_max_us = h.back();
  }
  s.frames_rejected_host = 0U;
  for (const auto& b : im.hosts) {
    if (b) s.frames_rejected_host += b->rx_stats().rejected();
  }
  for (const auto& l : im.links) {
    if (l) s.frames_rejected_host += l->rx_stats().rejected();
  }
  im.finish_loop();
  s.frames_rejected_fw = 0U;
  s.reels_active = 0;
  for (const auto& r : im.reels) {
    s.frames_rejected_fw += r->ctl->rx_stats().rejected();
    if (r->ctl->state() == protocol::ReelState::kActive) ++s.reels_active;
  }
  s.faults = im.outcomes;
  return s;
}

}  // namespace cdli::sil
