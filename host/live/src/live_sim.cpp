// SPDX-License-Identifier: Apache-2.0
#include "cdli/live/live_sim.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <optional>
#include <sstream>
#include <vector>

#include "can/can_backends.hpp"
#include "cdli/control/reel_link.hpp"
#include "cdli/mechanics/geometry.hpp"
#include "cdli/rt/spsc_queue.hpp"
#include "cdli/sil/bus_host.hpp"
#include "cdli/sim/gait_source.hpp"
#include "cdli/sim/machine_plant.hpp"
#include "cdli/sim/walker.hpp"
#include "cdli/vem/vem.hpp"
#include "reel/hil_slot.hpp"

namespace cdli::live {

namespace {

using board::HilActuators;
using board::HilRegion;
using board::HilSensors;

std::size_t uz(int i) {
  return static_cast<std::size_t>(i);
}

constexpr std::size_t kMaxFaults = 32U;

// A seqlock around a trivially copyable value, one writer (never waits), readers retry.
template <typename T>
struct Shared {
  std::atomic<std::uint32_t> seq{0U};
  T value{};
  void write(const T& v) { board::seqlock_write(seq, value, v); }
  bool read(T& out) const { return board::seqlock_read(seq, value, out); }
};

}  // namespace

std::string LiveSim::unsupported_reason(sil::FaultKind k) {
  switch (k) {
    case sil::FaultKind::kReelSilent:
      return "reel-silent is a cdli-reel process that stops answering: kill -STOP (stall) or kill -9 (lost) it";
    case sil::FaultKind::kCanDrop:
    case sil::FaultKind::kCanCorrupt:
    case sil::FaultKind::kCanDelay:
      return "the live buses are the kernel's (UDP or SocketCAN) and cdli-sim is only a node on them: "
             "CAN faults are the lockstep SIL's (cdli-sil --fault) or tc netem on the bus";
    case sil::FaultKind::kVemSilent:
      return "vem-silent is the cdli-vem process going silent: kill -STOP or kill -9 it";
    default:
      return {};
  }
}

std::string parse_command(const std::string& line, SimCommand& out) {
  std::string s = line;
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
  std::size_t b = 0;
  while (b < s.size() && s[b] == ' ') ++b;
  s = s.substr(b);
  out = SimCommand{};
  if (s == "clear") {
    out.kind = SimCommand::Kind::kClearFaults;
    return {};
  }
  if (s == "estop") {
    out.kind = SimCommand::Kind::kEStop;
    return {};
  }
  if (s == "estop-release") {
    out.kind = SimCommand::Kind::kEStopRelease;
    return {};
  }
  if (s.rfind("fault ", 0) == 0) {
    out.kind = SimCommand::Kind::kFault;
    std::string err = sil::parse_fault(s.substr(6), out.fault);
    if (!err.empty()) return err;
    const std::string why = LiveSim::unsupported_reason(out.fault.kind);
    if (!why.empty()) return "fault " + s.substr(6) + ": not injectable in the live system: " + why;
    return {};
  }
  return "unknown command '" + s + "' (expected: fault KIND@DELAY_S[,key=value...] | clear | estop | estop-release)";
}

struct LiveSim::Impl {
  LiveSimConfig cfg;
  mech::Machine machine;
  std::unique_ptr<sim::MachinePlant> plant;
  std::unique_ptr<vem::Vem> terrain_vem;  // ground heights for the walker only
  std::unique_ptr<sim::Walker> walker;
  Eigen::Isometry3d scene_from_world{Eigen::Isometry3d::Identity()};
  std::array<std::unique_ptr<can::CanPort>, 4> ports;
  std::array<std::unique_ptr<sil::SensorNode>, 4> sensors;
  std::string shm;
  HilRegion* hil{nullptr};
  int substeps{10};     // plant steps per tick
  int subs_per_ms{10};  // plant steps per simulated millisecond
  int sub_in_ms{0};
  int subs_per_sync{0};  // plant steps per board tick (synchronous boards), 0: off
  int sub_in_sync{0};
  std::uint64_t sync_ticks{0U};
  std::uint64_t sync_timeouts{0U};

  // One row per simulated millisecond: what a live failure needs to be read afterwards.
  struct RecRow {
    double t_s;
    std::int64_t wall_ns;
    std::array<std::uint8_t, 2> host_state;
    std::array<std::array<float, 3>, 2> p_m;
    std::array<std::array<float, 3>, 2> v_mps;
    std::array<float, 16> tension_N;
    std::array<float, 16> current_cmd_A;
    std::array<float, 16> cable_speed_mps;
    std::array<std::uint8_t, 16> flags;  // bit 0 enable, 1 brake, 2 stale
    std::array<float, 2> foot_fz_N;
  };
  std::vector<RecRow> rec;  // sized at create(), never grows
  std::size_t rec_next{0U};
  std::size_t rec_count{0U};
  int rec_after_stop_ms{-1};  // from the config; counts down once a host stopped
  bool rec_stopping{false};

  void record(std::int64_t now_ns, std::uint16_t dead) {
    if (rec.empty()) return;
    if (!rec_stopping && rec_after_stop_ms >= 0) {
      for (const std::uint8_t h : view.host_state) {
        if (h == static_cast<std::uint8_t>(control::HostState::kSafeStop) ||
            h == static_cast<std::uint8_t>(control::HostState::kEStop)) {
          rec_stopping = true;
        }
      }
    }
    if (rec_stopping) {
      if (rec_after_stop_ms <= 0) return;  // frozen on the first stop
      --rec_after_stop_ms;
    }
    RecRow& r = rec[rec_next];
    r.t_s = t_s;
    r.wall_ns = now_ns;
    r.host_state = view.host_state;
    for (int k = 0; k < 2; ++k) {
      const auto& x = plant->state(k);
      for (int a = 0; a < 3; ++a) {
        r.p_m[uz(k)][uz(a)] = static_cast<float>(x.p(a));
        r.v_mps[uz(k)][uz(a)] = static_cast<float>(x.v_cm(a));
      }
      r.foot_fz_N[uz(k)] = static_cast<float>(foot_wrench(k)(2));
    }
    for (int q = 0; q < 16; ++q) {
      const plant::ReelPlant& rp = plant->reel(q / 8, q % 8);
      r.tension_N[uz(q)] = static_cast<float>(rp.tension_N());
      r.current_cmd_A[uz(q)] = act[uz(q)].current_cmd_A;
      r.cable_speed_mps[uz(q)] = static_cast<float>(rp.cable_speed_mps());
      r.flags[uz(q)] =
          static_cast<std::uint8_t>((act[uz(q)].enable != 0U ? 1U : 0U) | (act[uz(q)].brake != 0U ? 2U : 0U) |
                                    (((dead >> static_cast<unsigned>(q)) & 1U) != 0U ? 4U : 0U));
    }
    rec_next = (rec_next + 1U) % rec.size();
    if (rec_count < rec.size()) ++rec_count;
  }

  rt::SpscQueue<SimCommand, 64> commands;
  Shared<HostView> host_view;
  Shared<SimStatus> status;

  // Real-time state.
  double t_s{0.0};
  std::uint64_t ticks{0U};
  std::uint64_t lag{0U};
  HostView view{};
  std::array<double, 2> release{1.0, 1.0};
  std::array<double, 2> active_since_s{-1.0, -1.0};
  std::array<mech::Wrench, 2> fixture{};
  bool walking{false};
  double walk_t0_s{0.0};
  sim::WalkerOutput wout{};
  std::array<std::uint32_t, 16> last_tick{};
  std::array<std::int64_t, 16> last_tick_ns{};
  std::array<bool, 16> seen{};
  std::array<HilActuators, 16> act{};
  std::array<bool, 16> encoder_lost{};
  std::array<std::uint32_t, 16> frozen_count{};
  bool estop{false};
  struct ActiveFault {
    sil::FaultSpec spec{};
    double from_s{0.0};
    bool used{false};
    bool on{false};
  };
  std::array<ActiveFault, kMaxFaults> faults{};
  std::uint64_t applied{0U};

  ~Impl() {
    if (hil != nullptr) {
      (void)::munmap(hil, sizeof(HilRegion));
      (void)::shm_unlink(shm.c_str());
    }
  }

  [[nodiscard]] Eigen::Isometry3d world_from_lab() const {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) T.linear()(r, c) = view.world_from_lab[uz(3 * r + c)];
      T.translation()(r) = view.world_from_lab[uz(9 + r)];
    }
    return T * scene_from_world;
  }

  [[nodiscard]] mech::Wrench fixture_wrench(int k) const {
    return sil::homing_fixture_wrench(machine.platform[uz(k)], plant->state(k));
  }

  [[nodiscard]] sim::PlatformKinematics truth(int k) const {
    return sil::platform_truth(machine.platform[uz(k)], plant->state(k));
  }

  void apply_reel_fault(const sil::FaultSpec& f, bool on) {
    const int k = f.reel / 8;
    const int j = f.reel % 8;
    plant::ReelPlant& rp = plant->reel(k, j);
    switch (f.kind) {
      case sil::FaultKind::kCableCut:
        if (on) rp.cut_cable();  // a cut cable stays cut
        break;
      case sil::FaultKind::kAdcStuck:
        rp.freeze_adc(on);
        break;
      case sil::FaultKind::kAdcRailLow:
        rp.force_adc_rail(on ? plant::ReelPlant::AdcRail::kLow : plant::ReelPlant::AdcRail::kNone);
        break;
      case sil::FaultKind::kAdcRailHigh:
        rp.force_adc_rail(on ? plant::ReelPlant::AdcRail::kHigh : plant::ReelPlant::AdcRail::kNone);
        break;
      case sil::FaultKind::kEncoderLoss:
        encoder_lost[uz(f.reel)] = on;
        break;
      default:
        break;
    }
  }

  void take_commands() {
    SimCommand c;
    while (commands.pop(c)) {
      ++applied;
      if (c.kind == SimCommand::Kind::kEStop || c.kind == SimCommand::Kind::kEStopRelease) {
        estop = c.kind == SimCommand::Kind::kEStop;
      } else if (c.kind == SimCommand::Kind::kClearFaults) {
        for (ActiveFault& a : faults) {
          if (a.on && sil::is_reel_fault(a.spec.kind)) apply_reel_fault(a.spec, false);
          a = ActiveFault{};
        }
      } else {
        for (ActiveFault& a : faults) {
          if (a.used) continue;
          a.used = true;
          a.spec = c.fault;
          a.from_s = t_s + c.fault.t_s;
          break;
        }
      }
    }
    for (ActiveFault& a : faults) {
      if (!a.used) continue;
      if (!a.on && t_s + 1e-9 >= a.from_s) {
        a.on = true;
        if (sil::is_reel_fault(a.spec.kind)) apply_reel_fault(a.spec, true);
      } else if (a.on && a.spec.dur_s > 0.0 && t_s >= a.from_s + a.spec.dur_s) {
        if (sil::is_reel_fault(a.spec.kind)) apply_reel_fault(a.spec, false);
        a = ActiveFault{};
      }
    }
  }

  [[nodiscard]] mech::Wrench foot_wrench(int k) const {
    mech::Wrench w = walking ? wout.foot[uz(k)].wrench_G : mech::Wrench::Zero();
    for (const ActiveFault& a : faults) {
      if (!a.on || a.spec.platform != k) continue;
      if (a.spec.kind == sil::FaultKind::kWrenchSpike) w(2) -= a.spec.force_N;
      if (a.spec.kind == sil::FaultKind::kPushOut) w(1) += (k == 0 ? 1.0 : -1.0) * a.spec.force_N;
    }
    return w;
  }

  // A board is stale until it first ticks, and once its tick has not moved for stale_reel_ms of
  // wall clock (not simulated time: a catch-up burst runs several plant milliseconds at once).
  [[nodiscard]] bool board_stale(int r, std::int64_t now_ns) const {
    return !seen[uz(r)] || static_cast<double>(now_ns - last_tick_ns[uz(r)]) * 1e-6 > cfg.stale_reel_ms;
  }

  // Triggers one control period of every synchronous board on the sample just written, and waits
  // (bounded) until the boards that are alive have written their commands.
  void sync_boards(std::int64_t now_ns) {
    std::uint32_t expected = 0U;
    for (int r = 0; r < 16; ++r) {
      if (!board_stale(r, now_ns)) ++expected;
    }
    hil->expected.store(expected, std::memory_order_relaxed);
    hil->acks.store(0U, std::memory_order_relaxed);
    (void)hil->tick_seq.fetch_add(1U, std::memory_order_release);
    board::hil_futex_wake(hil->tick_seq, INT_MAX);
    ++sync_ticks;
    if (expected == 0U) return;
    timespec deadline{};
    (void)::clock_gettime(CLOCK_MONOTONIC, &deadline);
    deadline.tv_nsec += cfg.sync_wait_us * 1000L;
    if (deadline.tv_nsec >= 1000000000L) {
      deadline.tv_nsec -= 1000000000L;
      ++deadline.tv_sec;
    }
    for (int i = 0; i < 32; ++i) {  // bounded: each wait ends with an answer or the deadline
      const std::uint32_t a = hil->acks.load(std::memory_order_acquire);
      if (a >= expected) return;
      if (!board::hil_futex_wait(hil->acks, a, deadline)) break;
    }
    if (hil->acks.load(std::memory_order_acquire) < expected) ++sync_timeouts;
  }

  void exchange_actuators(std::int64_t now_ns, std::uint16_t& dead, std::uint16_t& silent) {
    for (int r = 0; r < 16; ++r) {
      board::HilSlot& s = hil->slot[uz(r)];
      const int k = r / 8;
      const int j = r % 8;
      HilActuators a{};
      if (s.actuators_seq.load(std::memory_order_acquire) != 0U &&
          board::seqlock_read(s.actuators_seq, s.actuators, a)) {
        if (!seen[uz(r)] || a.tick != last_tick[uz(r)]) {
          last_tick[uz(r)] = a.tick;
          last_tick_ns[uz(r)] = now_ns;
        }
        seen[uz(r)] = true;
        act[uz(r)] = a;
      }
      const bool stale = board_stale(r, now_ns);
      if (!seen[uz(r)]) silent = static_cast<std::uint16_t>(silent | (1U << static_cast<unsigned>(r)));
      if (stale && seen[uz(r)]) dead = static_cast<std::uint16_t>(dead | (1U << static_cast<unsigned>(r)));
      // A board that is not running: the driver's enable drops and the spring brake engages.
      const HilActuators& u = act[uz(r)];
      plant->set_current_A(k, j, (!stale && u.enable != 0U) ? static_cast<double>(u.current_cmd_A) : 0.0);
      plant->set_brake(k, j, stale || u.brake != 0U);
    }
  }

  void write_sensors() {
    for (int r = 0; r < 16; ++r) {
      plant::ReelPlant& rp = plant->reel(r / 8, r % 8);
      HilSensors s{};
      if (!encoder_lost[uz(r)]) frozen_count[uz(r)] = rp.encoder_count();
      s.encoder_count = frozen_count[uz(r)];
      s.adc_counts = rp.adc_counts();
      s.driver_fault = 0U;
      s.estop = estop ? 1U : 0U;
      s.measured_current_A = static_cast<float>(rp.measured_current_A());
      s.temperature_C = static_cast<float>(rp.temperature_C());
      s.bus_voltage_V = static_cast<float>(rp.bus_voltage_V());
      s.encoder_ok = encoder_lost[uz(r)] ? 0U : 1U;
      // The sample's own instant on the simulated clock: the reel's signal path differentiates
      // over it (fw::hal::Clock::sample_time_us), and a catch-up writes several plant steps at
      // one wall time.
      s.sim_time_ns = static_cast<std::uint64_t>(std::llround(t_s * 1e9));
      board::HilSlot& slot = hil->slot[uz(r)];
      board::seqlock_write(slot.sensors_seq, slot.sensors, s);
    }
  }

  void walker_step() {
    if (!walker) return;
    const bool active = active_since_s[0] >= 0.0 && active_since_s[1] >= 0.0;
    if (!walking) {
      if (!active || release[0] > 0.0 || release[1] > 0.0) return;
      if (t_s < std::max(active_since_s[0], active_since_s[1]) + cfg.walk_from_s) return;
      walking = true;
      walk_t0_s = t_s;
    }
    std::array<sim::PlatformKinematics, 2> pk{truth(0), truth(1)};
    const vem::Vem* tv = terrain_vem.get();
    const sim::TerrainHeight terrain = [tv](double x, double y) {
      vem::GroundHit hit;
      return (tv != nullptr) && tv->ground(x, y, hit) ? hit.z_m : 0.0;
    };
    wout = walker->step(t_s - walk_t0_s, pk, world_from_lab(), terrain, 1e-3);
  }

  // One tick (tick_us of plant): the walker and the sensor nodes run on the millisecond
  // boundaries of simulated time, the HIL slots every substep.
  void one_tick(std::int64_t now_ns, std::uint16_t& dead, std::uint16_t& silent) {
    take_commands();
    for (int k = 0; k < 2; ++k) {
      const bool active =
          view.fresh && view.host_state[uz(k)] == static_cast<std::uint8_t>(control::HostState::kActive);
      if (active && active_since_s[uz(k)] < 0.0) active_since_s[uz(k)] = t_s;
      if (cfg.fixture == FixtureMode::kReleaseOnActive && active_since_s[uz(k)] >= 0.0) {
        release[uz(k)] = std::max(0.0, 1.0 - (t_s - active_since_s[uz(k)]) / sil::kHomingFixtureRamp_s);
      }
    }
    const double h = plant->step_s();
    for (int s = 0; s < substeps; ++s) {
      if (sub_in_ms == 0) walker_step();
      if (subs_per_sync > 0 && sub_in_sync == 0) sync_boards(now_ns);
      if (subs_per_sync > 0 && ++sub_in_sync == subs_per_sync) sub_in_sync = 0;
      exchange_actuators(now_ns, dead, silent);
      for (int k = 0; k < 2; ++k) {
        fixture[uz(k)] = release[uz(k)] > 0.0 ? mech::Wrench(release[uz(k)] * fixture_wrench(k)) : mech::Wrench::Zero();
        plant->set_foot_wrench(k, foot_wrench(k) + fixture[uz(k)]);
      }
      plant->step();
      t_s += h;
      write_sensors();
      if (++sub_in_ms == subs_per_ms) {
        sub_in_ms = 0;
        send_sensor_nodes();
        record(now_ns, dead);
      }
    }
  }

  void send_sensor_nodes() {
    for (int k = 0; k < 2; ++k) {
      const auto& pm = machine.platform[uz(k)];
      const mech::Mat3 R_sg = (plant->state(k).Q * pm.ft_rot_PF).transpose();
      mech::Wrench w = plant->ft_wrench_sensor(k);
      w.head<3>() -= R_sg * fixture[uz(k)].head<3>();
      w.tail<3>() -= R_sg * fixture[uz(k)].tail<3>();
      sensors[uz(2 * k)]->send_ft({w(0), w(1), w(2), w(3), w(4), w(5)});
      const sim::ImuSample im = plant->imu(k);
      sensors[uz(2 * k + 1)]->send_imu(
          {im.specific_force_mps2(0), im.specific_force_mps2(1), im.specific_force_mps2(2)},
          {im.rate_radps(0), im.rate_radps(1), im.rate_radps(2)});
    }
  }

  void tick(std::int64_t now_ns, int catch_up_ms) {
    HostView v;
    if (host_view.read(v)) view = v;
    std::uint16_t dead = 0U;
    std::uint16_t silent = 0U;
    const int n = 1 + std::max(0, catch_up_ms);
    for (int i = 0; i < n; ++i) {
      dead = 0U;
      silent = 0U;
      one_tick(now_ns, dead, silent);
    }
    ++ticks;
    lag += static_cast<std::uint64_t>(n - 1);
    SimStatus st;
    st.sim_time_s = t_s;
    st.ticks = ticks;
    st.lag_ticks = lag;
    st.host_state = view.host_state;
    st.fixture_on = {release[0] > 0.0, release[1] > 0.0};
    st.walking = walking;
    st.dead_reels = dead;
    st.silent_slots = silent;
    std::uint32_t af = 0U;
    for (const ActiveFault& a : faults) af += a.on ? 1U : 0U;
    st.active_faults = af;
    st.commands_applied = applied;
    st.sync_ticks = sync_ticks;
    st.sync_timeouts = sync_timeouts;
    st.commands_dropped = commands.drops();
    for (int k = 0; k < 2; ++k) {
      for (int j = 0; j < 8; ++j) st.tension_N[uz(k)][uz(j)] = static_cast<float>(plant->tension_N(k, j));
      for (int a = 0; a < 3; ++a) st.p_m[uz(k)][uz(a)] = static_cast<float>(plant->state(k).p(a));
    }
    for (int a = 0; a < 3; ++a) st.avatar_m[uz(a)] = static_cast<float>(wout.hip_world(a));
    status.write(st);
  }
};

LiveSim::LiveSim(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
LiveSim::~LiveSim() = default;

std::unique_ptr<LiveSim> LiveSim::create(const LiveSimConfig& cfg, std::string& error) {
  auto im = std::make_unique<Impl>();
  im->cfg = cfg;
  const std::string path = cfg.machine_file.empty() ? mech::default_config_path() : cfg.machine_file;
  error = mech::load_machine_file(path, im->machine);
  if (!error.empty()) return nullptr;
  if (!(cfg.plant_step_s > 0.0) || cfg.plant_step_s > 1.0e-3 + 1e-12) {
    error = "cdli-sim: --plant-step-us must be in (0, 1000]";
    return nullptr;
  }
  const long step_us = std::lround(cfg.plant_step_s * 1e6);
  if (step_us <= 0 || (1000L % step_us) != 0L) {
    error = "cdli-sim: --plant-step-us must divide 1000";
    return nullptr;
  }
  if (!(cfg.stale_reel_ms > 0.0)) {
    error = "cdli-sim: --stale-reel-ms must be > 0";
    return nullptr;
  }
  if (cfg.tick_us < step_us || (cfg.tick_us % step_us) != 0L || (1000L % cfg.tick_us) != 0L) {
    error = "cdli-sim: --tick-us must be a multiple of the plant step and divide 1000";
    return nullptr;
  }
  if (cfg.sync_period_us < 0 || (cfg.sync_period_us > 0 && (cfg.sync_period_us % step_us) != 0L) ||
      cfg.sync_wait_us < 0 || cfg.sync_wait_us > 100000L) {
    error = "cdli-sim: --sync-boards-us must be a multiple of the plant step (0: off), its wait 0..100000 us";
    return nullptr;
  }
  im->subs_per_sync = static_cast<int>(cfg.sync_period_us / step_us);
  if (cfg.recorder_ms < 0 || cfg.recorder_ms > 600000) {
    error = "cdli-sim: --recorder-ms must be 0..600000";
    return nullptr;
  }
  im->rec.resize(static_cast<std::size_t>(cfg.recorder_ms));
  im->rec_after_stop_ms = cfg.recorder_after_stop_ms;
  im->substeps = static_cast<int>(cfg.tick_us / step_us);
  im->subs_per_ms = static_cast<int>(1000L / step_us);
  sim::PlantOptions po;
  po.step_s = static_cast<double>(step_us) * 1e-6;
  po.seed = cfg.seed;
  po.sensor_noise = cfg.sensor_noise;
  im->plant = std::make_unique<sim::MachinePlant>(im->machine, po);

  for (std::size_t b = 0; b < 4; ++b) {
    if (cfg.buses[b].empty()) {
      error = "cdli-sim: bus " + std::to_string(b) + " is not set (--udp-base or --buses)";
      return nullptr;
    }
    can::OpenResult o = can::open_port(cfg.buses[b]);
    if (!o.port) {
      error = "cdli-sim: bus " + std::to_string(b) + " (" + cfg.buses[b] + "): " + o.error;
      return nullptr;
    }
    im->ports[b] = std::move(o.port);
    const auto k = static_cast<std::uint8_t>(b / 2U);
    im->sensors[b] =
        std::make_unique<sil::SensorNode>(*im->ports[b], (b % 2U == 0U) ? protocol::kFtNode : protocol::kImuNode, k,
                                          static_cast<std::uint16_t>(0x5E00U + b + (cfg.seed & 0xFFU)));
  }

  if (!cfg.scene_file.empty()) {
    auto scene = vem::load_scene(cfg.scene_file, error);
    if (!scene) return nullptr;
    vem::VemConfig vc;
    for (int k = 0; k < 2; ++k) {
      const auto& pm = im->machine.platform[uz(k)];
      vc.foot[uz(k)] = vem::FootBox{pm.foot_PF.lo, pm.foot_PF.hi};
    }
    im->terrain_vem = std::make_unique<vem::Vem>(*scene, vc);
    // The SIL's rule: the left foot's sole at home stands on the scene's ground under it.
    const auto& home = im->machine.platform[0].home;
    vem::GroundHit hit;
    const double gz = im->terrain_vem->ground(home.p.x(), home.p.y(), hit) ? hit.z_m : 0.0;
    im->scene_from_world.translation() = mech::Vec3(0.0, 0.0, gz - home.p.z());
  }
  if (cfg.gait != sil::GaitKind::kNone) {
    std::optional<sim::GaitSource> gs = sil::make_gait_source(cfg.gait, cfg.gait_file, cfg.gait_speed_m_s,
                                                              cfg.gait_cadence_steps_min, cfg.body_mass_kg, error);
    if (!gs) {
      error = "cdli-sim: gait: " + error;
      return nullptr;
    }
    im->walker = std::make_unique<sim::Walker>(sim::WalkerConfig::from_machine(im->machine), std::move(*gs));
  }

  // The HIL region: a fresh one each start (a stale one of a crashed run is replaced).
  im->shm = "/cdli-hil-" + cfg.hil_instance;
  (void)::shm_unlink(im->shm.c_str());
  const int fd = ::shm_open(im->shm.c_str(), O_RDWR | O_CREAT | O_EXCL, 0600);
  if (fd < 0) {
    error = "cdli-sim: cannot create the HIL region " + im->shm + ": " + std::strerror(errno);
    return nullptr;
  }
  if (::ftruncate(fd, static_cast<off_t>(sizeof(HilRegion))) != 0) {
    error = "cdli-sim: cannot size the HIL region " + im->shm + ": " + std::strerror(errno);
    (void)::close(fd);
    (void)::shm_unlink(im->shm.c_str());
    return nullptr;
  }
  void* p = ::mmap(nullptr, sizeof(HilRegion), PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
  (void)::close(fd);
  if (p == MAP_FAILED) {
    error = "cdli-sim: cannot map the HIL region " + im->shm + ": " + std::strerror(errno);
    (void)::shm_unlink(im->shm.c_str());
    return nullptr;
  }
  std::memset(p, 0, sizeof(HilRegion));
  im->hil = static_cast<HilRegion*>(p);
  // Valid sensors before the header: a reel that maps the region as soon as the magic is there
  // reads a homed encoder and the cable's tension, never zeros.
  im->write_sensors();
  im->hil->slots = board::kHilSlots;
  im->hil->sync_period_us = static_cast<std::uint32_t>(cfg.sync_period_us);
  im->hil->version = board::kHilVersion;
  std::atomic_thread_fence(std::memory_order_release);
  im->hil->magic = board::kHilMagic;
  return std::unique_ptr<LiveSim>(new LiveSim(std::move(im)));
}

void LiveSim::tick(std::int64_t now_ns, int catch_up_ms) {
  impl_->tick(now_ns, catch_up_ms);
}
bool LiveSim::submit(const SimCommand& c) {
  return impl_->commands.push(c);
}
std::string LiveSim::write_recorder(const std::string& path) const {
  const Impl& im = *impl_;
  FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return "cannot write the flight recorder to " + path + ": " + std::strerror(errno);
  std::fprintf(f, "t_s,wall_s,host0,host1");
  for (int k = 0; k < 2; ++k) std::fprintf(f, ",x%d,y%d,z%d,vx%d,vy%d,vz%d,foot_fz%d", k, k, k, k, k, k, k);
  for (int q = 0; q < 16; ++q) std::fprintf(f, ",T%d,i%d,v%d,fl%d", q, q, q, q);
  std::fprintf(f, "\n");
  const std::size_t n = im.rec.size();
  for (std::size_t i = 0; i < im.rec_count; ++i) {
    const Impl::RecRow& r = im.rec[(im.rec_next + n - im.rec_count + i) % n];
    std::fprintf(f, "%.4f,%.6f,%u,%u", r.t_s, static_cast<double>(r.wall_ns) * 1e-9, r.host_state[0], r.host_state[1]);
    for (std::size_t k = 0; k < 2; ++k) {
      std::fprintf(f, ",%.5f,%.5f,%.5f,%.4f,%.4f,%.4f,%.1f", static_cast<double>(r.p_m[k][0]),
                   static_cast<double>(r.p_m[k][1]), static_cast<double>(r.p_m[k][2]),
                   static_cast<double>(r.v_mps[k][0]), static_cast<double>(r.v_mps[k][1]),
                   static_cast<double>(r.v_mps[k][2]), static_cast<double>(r.foot_fz_N[k]));
    }
    for (std::size_t q = 0; q < 16; ++q) {
      std::fprintf(f, ",%.1f,%.3f,%.4f,%u", static_cast<double>(r.tension_N[q]),
                   static_cast<double>(r.current_cmd_A[q]), static_cast<double>(r.cable_speed_mps[q]), r.flags[q]);
    }
    std::fprintf(f, "\n");
  }
  const bool ok = std::fclose(f) == 0;
  return ok ? std::string{} : "cannot write the flight recorder to " + path;
}

void LiveSim::set_host_view(const HostView& v) {
  impl_->host_view.write(v);
}
bool LiveSim::status(SimStatus& out) const {
  return impl_->status.read(out);
}
const std::string& LiveSim::shm_name() const {
  return impl_->shm;
}

}  // namespace cdli::live
