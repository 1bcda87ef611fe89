// SPDX-License-Identifier: Apache-2.0
#include "cdli/sil/sil.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>

#include "can/can_backends.hpp"
#include "cdli/mechanics/compensation.hpp"
#include "cdli/mechanics/kinematics.hpp"
#include "cdli/mechanics/otd.hpp"
#include "cdli/sil/bus_host.hpp"
#include "cdli/sil/fault_port.hpp"
#include "cdli/sil/sil_hal.hpp"
#include "core/param_store.hpp"
#include "core/reel_controller.hpp"

namespace cdli::sil {

double CableStats::rms_error_N() const {
  return (err_n > 0.0) ? std::sqrt(err_sq_sum / err_n) : 0.0;
}

namespace {

// Each Sil gets its own bus names, so two instances in one process never share a bus.
std::atomic<std::uint64_t> g_instance{0U};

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
    mech::Wrench w = mech::Wrench::Zero();
    if (now_s() >= cfg.foot_wrench_from_s) {
      w = cfg.foot_wrench_G[static_cast<std::size_t>(k)];
    }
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
          host_rejected_at_inject[static_cast<std::size_t>(b)] =
              hosts[static_cast<std::size_t>(b)]->rx_stats().rejected();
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
        for (int r = first; r < first + count; ++r) {
          const int b = bus_of(r);
          const BusHost& h = *hosts[static_cast<std::size_t>(b)];
          const ReelView& v = h.reel((r % 8) % 4);
          const bool rej = h.rx_stats().rejected() > host_rejected_at_inject[static_cast<std::size_t>(b)];
          if (v.status.faults != 0U || latched(v.status.state) || v.age_cycles > 3U || rej) {
            o.host_detect_s = t - o.spec.t_s;
            const int k = r / 8;
            o.host_reaction =
                std::string(v.age_cycles > 3U ? "status of reel " + std::to_string(r) + " stale"
                            : (v.status.faults != 0U || latched(v.status.state))
                                ? "reel " + std::to_string(r) + " reports " + fault_bits(v.status.faults)
                                : "rejected frames counted on bus " + std::to_string(b)) +
                (stop[static_cast<std::size_t>(k)] ? "; platform " + std::to_string(k) + " controlled stop" : "");
            break;
          }
        }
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
    for (int b = 0; b < kBuses; ++b) {
      const int k = b / 2;
      std::array<float, kReelsPerBus> sp{};
      for (int i = 0; i < kReelsPerBus; ++i) {
        sp[static_cast<std::size_t>(i)] =
            static_cast<float>(setpoints[static_cast<std::size_t>(k)](static_cast<Eigen::Index>((b % 2) * 4 + i)));
      }
      hosts[static_cast<std::size_t>(b)]->send(sp, stop[static_cast<std::size_t>(k)]);
    }
    const auto t1 = std::chrono::steady_clock::now();
    if (host_us.size() < host_us.capacity()) {
      host_us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    }
  }

  void record() {
    bool all = true;
    for (const auto& h : hosts) all = all && h->all_active_once();
    if (all && t_running_s < 0.0) t_running_s = now_s();
    const bool running = t_running_s >= 0.0;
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
        for (int a = 0; a < 3; ++a) {
          row.p_m[static_cast<std::size_t>(k * 3 + a)] = static_cast<float>(plant->state(k).p(a));
        }
      }
      trace.push_back(row);
    }
  }

  void step_ms() {
    update_faults();
    // The homing fixture: until the host has sent the homing command, each platform is held at
    // its home pose with its cables straight at the plant's preset tension (the brakes hold the
    // reels), so the length offsets the host sends are those of the true pose.
    if (hosts[0]->cycle() <= BusHost::kHomeCycle) {
      for (int k = 0; k < 2; ++k)
        plant->reset(k, machine.platform[static_cast<std::size_t>(k)].home, kFixtureTension_N);
    }
    for (int s = 0; s < substeps; ++s) {
      clock.t_us += step_us;
      if ((clock.t_us % cfg.fw_period_us) == 0U) {
        for (auto& n : reels) {
          n->ctl->poll();
          n->io.apply();
        }
      }
      for (auto& p : host_ports) p->pump();
      for (auto& n : reels) n->port->pump();
      for (int k = 0; k < 2; ++k) plant->set_foot_wrench(k, foot_wrench(k));
      plant->step();
    }
    ++cycles;
    // The sensor nodes sample at 1 kHz: F/T on each platform's first bus, the IMU on its second.
    for (int k = 0; k < 2; ++k) {
      const mech::Wrench w = plant->ft_wrench_sensor(k);
      sensors[static_cast<std::size_t>(2 * k)]->send_ft({w(0), w(1), w(2), w(3), w(4), w(5)});
      const sim::ImuSample im = plant->imu(k);
      sensors[static_cast<std::size_t>(2 * k + 1)]->send_imu(
          {im.specific_force_mps2(0), im.specific_force_mps2(1), im.specific_force_mps2(2)},
          {im.rate_radps(0), im.rate_radps(1), im.rate_radps(2)});
    }
    host_cycle();
    record();
    observe_faults();
  }
};

Sil::Sil(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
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
      home_m[static_cast<std::size_t>(i)] = kin.rho_m(static_cast<Eigen::Index>((b % 2) * 4 + i));
    }
    im->hosts[static_cast<std::size_t>(b)] = std::make_unique<BusHost>(
        *im->host_ports[static_cast<std::size_t>(b)], (b % 2) * 4, home_m, static_cast<std::uint16_t>(0xB000U + b));
    im->sensors[static_cast<std::size_t>(b)] = std::make_unique<SensorNode>(
        *im->sensor_ports[static_cast<std::size_t>(b)], (b % 2 == 0) ? protocol::kFtNode : protocol::kImuNode,
        static_cast<std::uint8_t>(k), static_cast<std::uint16_t>(0x5E00U + b));
  }
  for (auto& n : im->reels) n->ctl->init();
  im->compute_static_setpoints();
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
  for (const auto& b : im.hosts) s.frames_rejected_host += b->rx_stats().rejected();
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
