// SPDX-License-Identifier: Apache-2.0
#include "cdli/bridge/bridge.hpp"

#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>

#include "can/can_backends.hpp"
#include "cdli/bridge/reel_entry.hpp"
#include "cdli/protocol/protocol.hpp"
#include "core/reel_params.hpp"
#include "core/tension_control.hpp"

namespace cdli::bridge {

namespace {

constexpr std::int64_t kPeriodNs = 1000000;
constexpr std::uint32_t kPlatformStateEvery = 10U;  // 100 Hz to the VEM and the dashboard
constexpr std::uint32_t kReelStatesEvery = 25U;     // 40 Hz to the dashboard
constexpr std::uint32_t kStatsEvery = 100U;         // 10 Hz
constexpr std::uint32_t kClearCycles = 40U;         // the operator's clear-faults window

std::int64_t realtime_ns() {
  timespec ts{};
  (void)clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

void fill_platform(int k, const control::MachineController& ctl, control::HostState state, std::int64_t now_ns,
                   cdli_msg_PlatformState& s) {
  const control::PlatformOutputs& o = ctl.platform(k).output();
  const control::PlatformReport& rep = ctl.output().platform[static_cast<std::size_t>(k)];
  s = cdli_msg_PlatformState{};
  s.platform = static_cast<std::uint8_t>(k);
  s.stamp_ns = now_ns;
  s.host_state = static_cast<std::uint8_t>(state);
  s.stop_phase = static_cast<std::uint8_t>(rep.stop);
  s.p_m = {o.pose.p.x(), o.pose.p.y(), o.pose.p.z()};
  const Eigen::Quaterniond q(o.pose.Q);
  s.q_wxyz[0] = q.w();
  s.q_wxyz[1] = q.x();
  s.q_wxyz[2] = q.y();
  s.q_wxyz[3] = q.z();
  s.v_m_s = {o.twist_G(0), o.twist_G(1), o.twist_G(2)};
  s.w_rad_s = {o.twist_G(3), o.twist_G(4), o.twist_G(5)};
  for (int i = 0; i < 6; ++i) {
    s.h_a[i] = o.h_a_G(i);
    s.h_r[i] = o.h_r_G(i);
    s.dof_class[i] = static_cast<std::uint8_t>(o.classes[static_cast<std::size_t>(i)]);
  }
  s.otd_margin_N = static_cast<float>(o.otd_margin_N);
  s.otd_status = static_cast<std::uint8_t>(o.otd_status);
  for (int i = 0; i < 8; ++i) s.tension_setpoint_N[i] = static_cast<float>(rep.setpoints_N(i));
  s.hazards = rep.hazards;
  const Eigen::Isometry3d& T = ctl.world_from_lab();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) s.world_from_lab[3 * r + c] = T.linear()(r, c);
    s.world_from_lab[9 + r] = T.translation()(r);
  }
}

constexpr std::size_t kMaxParticipants = 64;

// ContactDds keeps its entities to itself: its two contact readers are found as the readers of
// the contact topics in the one participant its open() added to the domain.
std::string find_contact_readers(dds_domainid_t domain, const std::array<dds_entity_t, kMaxParticipants>& before,
                                 dds_return_t n_before, std::array<dds_entity_t, 2>& out) {
  std::array<dds_entity_t, kMaxParticipants> after{};
  const dds_return_t na = dds_lookup_participant(domain, after.data(), after.size());
  if (na < 0) return std::string("dds_lookup_participant: ") + dds_strretcode(na);
  const auto nb = static_cast<std::size_t>(std::min<dds_return_t>(n_before, static_cast<dds_return_t>(before.size())));
  const auto nn = static_cast<std::size_t>(std::min<dds_return_t>(na, static_cast<dds_return_t>(after.size())));
  dds_entity_t pp = 0;
  int added = 0;
  for (std::size_t i = 0; i < nn; ++i) {
    bool old = false;
    for (std::size_t j = 0; j < nb; ++j) old = old || before[j] == after[i];
    if (!old) {
      pp = after[i];
      ++added;
    }
  }
  if (added != 1) {
    return "cannot tell the contact subscriber's participant (" + std::to_string(added) +
           " participants appeared while it opened)";
  }
  for (std::size_t f = 0; f < 2; ++f) {
    const int n = find_readers(pp, haptics::kContactTopic[f], &out[f], 1);
    if (n != 1) {
      return std::string("no single reader of ") + haptics::kContactTopic[f] + " to wait on (" +
             (n < 0 ? dds_strretcode(n) : std::to_string(n).c_str()) + ")";
    }
  }
  return {};
}

const char* const kLatchedReason =
    "self-test: reels latched in TIMEOUT/FAULT/ESTOP (clear faults to release them; latched_text() names them)";

}  // namespace

LatchedReels latched_reels(const std::array<const control::ReelLink*, 4>& links, std::uint32_t max_age_cycles) {
  LatchedReels l = 0U;
  for (std::size_t p = 0; p < 2; ++p) {
    for (std::size_t n = 0; n < 8; ++n) {
      const control::ReelLink* link = links[p * 2U + n / 4U];
      if (link == nullptr) continue;
      const control::ReelFeedback& fb = link->reel(static_cast<std::uint8_t>(n));
      const bool st = fb.statuses > 0U && fb.status_age <= max_age_cycles;
      const bool hb = fb.heartbeats > 0U && fb.heartbeat_age <= max_age_cycles;
      if (!st && !hb) continue;
      // The newer of the two says what the reel is now (a status at 1 kHz, a heartbeat at 10 Hz).
      const std::uint8_t s = st && (!hb || fb.status_age <= fb.heartbeat_age) ? fb.status.state : fb.heartbeat.state;
      if (s >= static_cast<std::uint8_t>(protocol::ReelState::kTimeout) &&
          s <= static_cast<std::uint8_t>(protocol::ReelState::kEStop)) {
        l |= static_cast<LatchedReels>(s) << (4U * (p * 8U + n));
      }
    }
  }
  return l;
}

std::string describe_readmission(const HazardEvent& e) {
  std::string reels;
  for (int n = 0; n < 8; ++n) {
    if (((e.readmitted_reels >> n) & 1U) == 0U) continue;
    reels += reels.empty() ? "" : "+";
    reels += static_cast<char>('0' + n);
  }
  const bool several = reels.size() > 1U;
  return "platform " + std::to_string(e.platform) + (several ? ": reels " : ": reel ") + reels + " silent " +
         std::to_string(e.silent_cycles) + " cycles, heard again: re-admitted (" + std::to_string(e.readmissions) +
         " so far)";
}

std::string describe_latched(LatchedReels l) {
  std::string out;
  for (int p = 0; p < 2; ++p) {
    for (int n = 0; n < 8; ++n) {
      const std::uint8_t s = latched_state(l, p, n);
      if (s == 0U) continue;
      if (!out.empty()) out += ", ";
      out += p == 0 ? "left reel " : "right reel ";
      out += std::to_string(n);
      out += s == static_cast<std::uint8_t>(protocol::ReelState::kTimeout) ? " TIMEOUT"
             : s == static_cast<std::uint8_t>(protocol::ReelState::kFault) ? " FAULT"
                                                                           : " ESTOP";
    }
  }
  return out;
}

Bridge::~Bridge() {
  stop();
}

std::string Bridge::open(const BridgeOptions& opt) {
  opt_ = opt;
  std::string err = mech::load_machine_file(opt.config_path, machine_);
  if (!err.empty()) return err;
  const std::uint16_t epoch =
      opt.epoch != 0U ? opt.epoch : static_cast<std::uint16_t>(((rt::mono_ns() / 1000) & 0xFFFF) | 1);
  epoch_ = epoch;
  for (std::size_t b = 0; b < 4; ++b) {
    ports_[b] = can::open_port(opt.buses[b]);
    if (!ports_[b].port) return "bus " + std::to_string(b) + " (" + opt.buses[b] + "): " + ports_[b].error;
    control::ReelLinkConfig lc;
    lc.platform = static_cast<std::uint8_t>(b / 2U);
    lc.first_node = static_cast<std::uint8_t>((b % 2U) * 4U);
    lc.reel_count = 4;
    lc.ft_node = (b % 2U) == 0U;  // shipped layout: F/T on the first bus, the IMU on the second
    lc.imu_node = (b % 2U) == 1U;
    lc.epoch = epoch;
    links_[b] = std::make_unique<control::ReelLink>(*ports_[b].port, lc);
  }
  if (!(opt.reel_rate_Hz >= 100.0 && opt.reel_rate_Hz <= 20000.0)) {
    return "reel rate " + std::to_string(opt.reel_rate_Hz) + " Hz is outside 100-20000 Hz";
  }
  control::MachineControllerConfig cc = opt.control;
  control::match_reel_bandwidth(cc.platform, fw::tension_bandwidth_rad_s(static_cast<float>(opt.reel_rate_Hz)));
  ctl_ = std::make_unique<control::MachineController>(
      machine_, std::array<control::ReelLink*, 4>{links_[0].get(), links_[1].get(), links_[2].get(), links_[3].get()},
      cc);
  stats_ = std::make_unique<rt::CycleStats>(kPeriodNs);
  if (opt.recorder_cycles > 0U) recorder_ = std::make_unique<CycleRecorder>(opt.recorder_cycles);
  inbox_[0] = std::make_unique<haptics::ContactInbox>(0U);
  inbox_[1] = std::make_unique<haptics::ContactInbox>(1U);
  if (opt.dds) {
    node_ = std::make_unique<dds::Node>();
    dds::NodeOptions no;
    no.domain = opt.domain;
    no.machine = opt.machine;
    std::string e = node_->open(no);
    if (!e.empty()) return e;
    contacts_dds_ = std::make_unique<haptics::ContactDds>();
    std::array<dds_entity_t, kMaxParticipants> before{};
    const dds_return_t nb = dds_lookup_participant(opt.domain, before.data(), before.size());
    if (nb < 0) return std::string("dds_lookup_participant: ") + dds_strretcode(nb);
    std::string ce;
    if (!contacts_dds_->open(opt.domain, false, true, ce, opt.machine)) return "contact sets: " + ce;
    for (std::size_t t = 0; t < dds::kTopics; ++t) {
      const auto topic = static_cast<dds::Topic>(t);
      const bool sub = topic == dds::Topic::kCommand;
      if ((sub ? node_->reader(topic) : node_->writer(topic)) <= 0) return node_->error();
    }
    if (opt.dds_poll_ms <= 0) {
      std::string we = find_contact_readers(opt.domain, before, nb, contact_readers_);
      if (!we.empty()) return "contact sets: " + we;
      waiter_ = std::make_unique<DdsWaiter>();
      we = waiter_->open();
      for (std::size_t f = 0; f < 2 && we.empty(); ++f)
        we = waiter_->add_reader(contact_readers_[f], haptics::kContactTopic[f]);
      if (we.empty()) we = waiter_->add_reader(node_->reader(dds::Topic::kCommand), "command");
      if (!we.empty()) return "DDS waitset: " + we;
    }
    if (!opt.token_path.empty()) {
      dds::Token tok{};
      bool created = false;
      const std::string te = dds::load_or_create_token(opt.token_path, tok, created);
      if (!te.empty()) return "operator token: " + te;
      verifier_ = std::make_unique<dds::Verifier>(tok);
    }
  }
  return {};
}

void Bridge::start() {
  if (running_.load() || !ctl_) return;
  stop_ = false;
  running_ = true;
  rt_thread_ = std::thread([this] { rt_loop(); });
  if (opt_.dds) dds_thread_ = std::thread([this] { dds_loop(); });
}

void Bridge::stop() {
  stop_ = true;
  if (waiter_) waiter_->stop();  // the DDS thread leaves its wait at once
  if (rt_thread_.joinable()) rt_thread_.join();
  if (dds_thread_.joinable()) dds_thread_.join();
  if (running_.load()) {
    // Both writers have stopped: the final figures, not those of up to 100 cycles before.
    contact_age_.publish();
    contact_handover_age_.publish();
  }
  running_ = false;
}

void Bridge::rt_loop() {
  rt_report_ = rt::setup_current_thread(opt_.rt);
  rt::PeriodicTimer timer(kPeriodNs);
  timer.start(rt::mono_ns());
  std::int64_t last_wake = -1;
  std::array<std::uint16_t, 2> last_hazards{};
  std::array<std::uint64_t, 2> last_readmissions{};
  std::array<haptics::ContactSet, 2> sets{};
  std::uint32_t k = 0U;
  const std::array<const control::ReelLink*, 4> links{links_[0].get(), links_[1].get(), links_[2].get(),
                                                      links_[3].get()};
  LatchedReels latched_now = 0U;
  const char* note = nullptr;  // the bridge's own refusal, shown until the next operator action
  while (!stop_.load(std::memory_order_relaxed)) {
    const std::int64_t wake = timer.wait();
    const double dt_s = last_wake < 0 ? 1e-3 : static_cast<double>(wake - last_wake) * 1e-9;
    last_wake = wake;
    // Read: operator actions (already authorised by the DDS thread) and the newest contact sets.
    RtOp op{};
    while (ops_.pop(op) || ops_local_.pop(op)) {
      note = nullptr;
      switch (op) {
        case RtOp::kEStop:
          ctl_->estop();
          break;
        case RtOp::kStop:
          ctl_->stop();
          break;
        case RtOp::kArm:
          // The sequencer would clear latched reels itself while arming: the operator does it.
          if (latched_now != 0U) {
            note = "arm: refused, reels are latched (clear faults first; latched_text() names them)";
          } else {
            (void)ctl_->arm();  // a refusal shows in reason()
          }
          break;
        case RtOp::kActivate:
          (void)ctl_->activate();
          break;
        case RtOp::kReset:
          (void)ctl_->reset();
          break;
        case RtOp::kClearFaults:
          note = clear_latched(latched_now);
          break;
      }
    }
    std::array<const haptics::ContactSet*, 2> fresh{nullptr, nullptr};
    for (std::size_t f = 0; f < 2; ++f) {
      if (inbox_[f]->take(sets[f])) {
        fresh[f] = &sets[f];
        if (full_sample(sets[f].stamp_ns, full_stamp_take_ns_[f])) {
          const std::int64_t age_ns = rt::mono_ns() - sets[f].stamp_ns;
          if (age_ns >= 0 && age_ns < 1000000000LL) contact_age_.record(static_cast<double>(age_ns) * 1e-3);
        }
      }
    }
    // Compute and write (the controller sends the setpoints on the buses itself).
    const control::MachineOutputs& out = ctl_->step(static_cast<double>(wake) * 1e-9, dt_s, fresh);
    if (recorder_) {
      if (out.state == control::HostState::kSafeStop || out.state == control::HostState::kEStop) recorder_->stop();
      recorder_->record(static_cast<double>(wake) * 1e-9, dt_s, *ctl_, out, links);
    }
    // The start-up self-test's latched-reel check: the controller's READY admits latched reels
    // (its arming sequence would clear them); the bridge holds SELF_TEST until none is latched.
    latched_now = latched_reels(links);
    clear_step(latched_now);
    const bool gated =
        latched_now != 0U && (out.state == control::HostState::kSelfTest || out.state == control::HostState::kReady);
    const control::HostState shown = gated ? control::HostState::kSelfTest : out.state;
    latched_.store(latched_now, std::memory_order_relaxed);
    state_.store(static_cast<std::uint8_t>(shown), std::memory_order_relaxed);
    reason_.store(gated ? kLatchedReason : (note != nullptr ? note : ctl_->reason()),
                  std::memory_order_relaxed);  // static strings only
    // Hand over to the non-real-time side: never waits; a full queue is a counted drop.
    for (std::size_t p = 0; p < 2; ++p) {
      recoveries_[p].store(out.platform[p].reel_silent_recoveries, std::memory_order_relaxed);
      const std::uint16_t appeared = static_cast<std::uint16_t>(out.platform[p].hazards & ~last_hazards[p]);
      last_hazards[p] = out.platform[p].hazards;
      if (appeared != 0U) {
        HazardEvent e{wake, static_cast<std::uint8_t>(p), appeared, static_cast<std::uint8_t>(out.state), {}};
        const char* why =
            (appeared & control::kHazSequence) != 0U ? ctl_->sequencer(static_cast<int>(p)).failure() : ctl_->reason();
        for (std::size_t c = 0; c + 1U < e.text.size() && why != nullptr && why[c] != '\0'; ++c) e.text[c] = why[c];
        (void)hazards_.push(e);
        (void)hazard_events_dds_.push(e);
      }
      const control::PlatformReport& rep = out.platform[p];
      if (rep.reel_silent_recoveries != last_readmissions[p]) {
        last_readmissions[p] = rep.reel_silent_recoveries;
        HazardEvent e{wake, static_cast<std::uint8_t>(p), 0U, static_cast<std::uint8_t>(out.state), {}};
        e.readmitted_reels = rep.readmitted_reels;
        e.silent_cycles = rep.readmitted_after_cycles;
        e.readmissions = rep.reel_silent_recoveries;
        (void)hazards_.push(e);
        (void)hazard_events_dds_.push(e);
      }
    }
    ++k;
    if (opt_.dds) {
      if (k % kPlatformStateEvery == 0U) {
        for (int p = 0; p < 2; ++p) {
          cdli_msg_PlatformState s;
          fill_platform(p, *ctl_, shown, wake, s);
          (void)pub_platform_.push(s);
        }
      }
      if (k % kReelStatesEvery == 0U) {
        for (std::size_t p = 0; p < 2; ++p) {
          ReelSnapshot rs{};
          rs.head.platform = static_cast<std::uint8_t>(p);
          rs.head.stamp_ns = wake;
          rs.head.tau_min_N = static_cast<float>(machine_.tension_min_N);
          rs.head.tau_max_N = static_cast<float>(machine_.tension_max_N);
          for (std::uint8_t i = 0; i < 8U; ++i) {
            const control::ReelLink& link = *links_[p * 2U + i / 4U];
            cdli_msg_ReelEntry& e = rs.entries[i];
            fill_reel_entry(i, link.reel(i), e);
            e.setpoint_N = static_cast<float>(out.platform[p].setpoints_N(i));
            e.rx_rejects = link.rx_stats().rejected();
          }
          for (std::size_t b = 0; b < 2; ++b) {
            const control::ReelLink& link = *links_[p * 2U + b];
            const RxSplit x = split_rx(link.rx_stats(), link.counters());
            rs.head.bus_rx_frames[b] = x.frames;
            rs.head.bus_rx_errors[b] = x.errors;
            rs.head.bus_rx_no_epoch[b] = x.no_epoch;
            rs.head.bus_rx_foreign[b] = x.foreign;
          }
          std::uint64_t tx_failed = 0U;
          for (const auto& l : links_) tx_failed += l->counters().tx_failed;
          tx_failed_.store(sat32(tx_failed), std::memory_order_relaxed);
          (void)pub_reels_.push(rs);
        }
      }
    }
    if (k % kStatsEvery == 0U) contact_age_.publish();
    cycles_.store(k, std::memory_order_relaxed);
    stats_->record(wake, rt::mono_ns(), timer.skipped());
  }
}

const char* Bridge::clear_latched(LatchedReels latched) {
  const control::HostState s = ctl_->state();
  if (s != control::HostState::kSelfTest && s != control::HostState::kReady) {
    return "clear faults: refused, only in SELF_TEST or READY (reset a stopped host first)";
  }
  if (latched == 0U) return "clear faults: no reel is latched";
  clear_countdown_ = kClearCycles;
  return nullptr;
}

void Bridge::clear_step(LatchedReels latched) {
  if (clear_countdown_ == 0U) return;
  --clear_countdown_;
  const control::HostState s = ctl_->state();
  if (s != control::HostState::kSelfTest && s != control::HostState::kReady) {
    clear_countdown_ = 0U;  // the host moved on (e-stop, ...): the window ends
    return;
  }
  // A TIMEOUT's cause is gone for the firmware only once valid setpoints flow again: disabled
  // ones (nothing is energised) to the buses of latched reels for the whole window, and the
  // ClearFaults twice inside it (a lost frame), only to reels still latched.
  const std::array<double, control::kReelsPerPlatform> zero{};
  const bool send_clear = clear_countdown_ == kClearCycles - 10U || clear_countdown_ == kClearCycles - 20U;
  for (std::size_t b = 0; b < 4; ++b) {
    bool any = false;
    const int p = static_cast<int>(b / 2U);
    for (int n = static_cast<int>(b % 2U) * 4; n < static_cast<int>(b % 2U) * 4 + 4; ++n) {
      if (latched_state(latched, p, n) == 0U) continue;
      any = true;
      if (send_clear && links_[b]->command(static_cast<std::uint8_t>(n), protocol::Command::kClearFaults)) {
        clears_sent_.fetch_add(1U, std::memory_order_relaxed);
      }
    }
    if (any) (void)links_[b]->setpoints(protocol::SetpointMode::kDisabled, zero, 0U);
  }
}

void Bridge::dds_loop() {
  std::uint32_t event_seq = 0U;
  cdli_msg_Geometry g{};
  for (int a = 0; a < 3; ++a) g.frame_m[a] = machine_.frame_size_m(a);
  for (std::size_t p = 0; p < 2; ++p) {
    const mech::PlatformModel& pm = machine_.platform[p];
    for (std::size_t i = 0; i < 8; ++i) {
      for (int a = 0; a < 3; ++a) {
        g.anchor_m[p][i][a] = pm.anchor[i](a);
        g.attach_PF_m[p][i][a] = pm.attach_PF[i](a);
      }
    }
    for (int a = 0; a < 3; ++a) {
      g.ws_lo_m[p][a] = pm.ws.lo(a);
      g.ws_hi_m[p][a] = pm.ws.hi(a);
    }
  }
  g.tilt_deg = machine_.platform[0].ws_tilt_rad * 180.0 / 3.14159265358979323846;
  g.tau_min_N = static_cast<float>(machine_.tension_min_N);
  g.tau_max_N = static_cast<float>(machine_.tension_max_N);
  (void)node_->write(dds::Topic::kGeometry, &g);
  std::uint32_t tick = 0U;
  // The periodic outputs (state, statistics, events, the parameter service) every 1 ms; contact
  // sets and commands as soon as they arrive (waitset), or every poll in the old poll mode.
  std::int64_t next_ns = rt::mono_ns() + kPeriodNs;
  while (!stop_.load(std::memory_order_relaxed)) {
    if (waiter_) {
      const std::int64_t now = rt::mono_ns();
      if (now < next_ns) {
        const DdsWaiter::Wake w = waiter_->wait_until(next_ns);
        if (w == DdsWaiter::Wake::kStop) break;
        if (w == DdsWaiter::Wake::kData) {
          take_inputs();
          continue;
        }
        if (w == DdsWaiter::Wake::kError) {
          // Counted (dds_wait_errors()); never a busy loop: the rest of this period is slept.
          const std::int64_t left = next_ns - rt::mono_ns();
          if (left > 0) std::this_thread::sleep_for(std::chrono::nanoseconds(left));
        }
      }
      next_ns += kPeriodNs;
      if (next_ns <= now) next_ns = now + kPeriodNs;  // behind: no burst of catch-up rounds
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(opt_.dds_poll_ms > 0 ? opt_.dds_poll_ms : 1));
    }
    ++tick;
    take_inputs();
    publish_outputs(tick, event_seq);
  }
}

void Bridge::take_inputs() {
  (void)contacts_dds_->poll(*inbox_[0], *inbox_[1]);
  // The DDS thread's share of the age: publication to the hand-over (the newest set per foot).
  for (std::size_t f = 0; f < 2; ++f) {
    const std::uint64_t acc = inbox_[f]->accepted();
    if (acc == inbox_seen_[f]) continue;
    inbox_seen_[f] = acc;
    const std::int64_t stamp_ns = inbox_[f]->last_good().stamp_ns;
    if (!full_sample(stamp_ns, full_stamp_handover_ns_[f])) continue;
    const std::int64_t age_ns = rt::mono_ns() - stamp_ns;
    if (age_ns >= 0 && age_ns < 1000000000LL) contact_handover_age_.record(static_cast<double>(age_ns) * 1e-3);
    if (contact_handover_age_.histogram().count() % 100U == 1U) contact_handover_age_.publish();
  }
  // Operator commands: authority is checked here, before anything reaches the real-time side.
  std::array<cdli_msg_Command, 8> cmds{};
  const int n = node_->take(dds::Topic::kCommand, cmds.data(), sizeof(cdli_msg_Command), 8);
  for (int i = 0; i < n; ++i) {
    const cdli_msg_Command& c = cmds[static_cast<std::size_t>(i)];
    cdli_msg_CommandReply rep{};
    rep.nonce = c.nonce;
    dds::Verdict v = dds::Verdict::kBadMac;
    if (verifier_) {
      v = verifier_->check(c, realtime_ns());
    } else if (!dds::needs_authority(static_cast<dds::CommandOp>(c.op))) {
      v = dds::Verdict::kNoAuthorityNeeded;
    }
    const bool ok = v == dds::Verdict::kOk || v == dds::Verdict::kNoAuthorityNeeded;
    bool queued = false;
    if (ok) {
      switch (static_cast<dds::CommandOp>(c.op)) {
        case dds::CommandOp::kEStop:
          queued = ops_.push(RtOp::kEStop);
          break;
        case dds::CommandOp::kDisable:
          queued = ops_.push(RtOp::kStop);
          break;
        case dds::CommandOp::kArm:
          queued = ops_.push(RtOp::kArm);
          break;
        case dds::CommandOp::kClearFaults:
          queued = ops_.push(RtOp::kClearFaults);
          break;
        case dds::CommandOp::kActivate:
        case dds::CommandOp::kSetMode:
          queued = ops_.push(RtOp::kActivate);
          break;
        case dds::CommandOp::kReset:
          queued = ops_.push(RtOp::kReset);
          break;
        case dds::CommandOp::kParamGet:
        case dds::CommandOp::kParamSet:
        case dds::CommandOp::kParamSave:
          if (param_request(c, rep)) continue;  // the reel's answer is the reply
          (void)node_->write(dds::Topic::kCommandReply, &rep);
          continue;
        default:
          break;
      }
    }
    rep.accepted = queued ? 1U : 0U;
    rep.code = static_cast<std::uint16_t>(v);
    const char* why = !ok ? dds::to_string(v) : (queued ? "queued" : "not supported by this bridge yet");
    (void)std::snprintf(rep.text, sizeof(rep.text), "%s", why);
    (void)node_->write(dds::Topic::kCommandReply, &rep);
  }
}

void Bridge::publish_outputs(std::uint32_t tick, std::uint32_t& event_seq) {
  param_poll(rt::mono_ns());
  cdli_msg_PlatformState ps{};
  while (pub_platform_.pop(ps)) (void)node_->write(dds::Topic::kPlatformState, &ps);
  ReelSnapshot rs{};
  while (pub_reels_.pop(rs)) {
    for (std::size_t b = 0; b < 2; ++b)
      bus_rx_[rs.head.platform & 1U][b] = {rs.head.bus_rx_frames[b], rs.head.bus_rx_errors[b],
                                           rs.head.bus_rx_no_epoch[b], rs.head.bus_rx_foreign[b]};
    rs.head.reels = {8, 8, rs.entries.data(), false};
    (void)node_->write(dds::Topic::kReelStates, &rs.head);
  }
  // The self-test's latched reels, once per change, for the dashboard's event log (compact: the
  // text holds 96 characters; L2T = left reel 2 TIMEOUT, F FAULT, E ESTOP).
  const LatchedReels held = state() == control::HostState::kSelfTest ? latched() : 0U;
  if (held != event_latched_) {
    event_latched_ = held;
    if (held != 0U) {
      cdli_msg_SafetyEvent ev{};
      ev.stamp_ns = rt::mono_ns();
      ev.seq = event_seq++;
      ev.source = 0;
      ev.severity = 1;
      ev.platform = 255;
      ev.reel = 255;
      std::string t = "self-test holds, clear faults to release:";
      for (int p = 0; p < 2; ++p) {
        for (int n = 0; n < 8; ++n) {
          const std::uint8_t ls = latched_state(held, p, n);
          if (ls == 0U) continue;
          t += p == 0 ? " L" : " R";
          t += static_cast<char>('0' + n);
          t += ls == static_cast<std::uint8_t>(protocol::ReelState::kTimeout) ? 'T'
               : ls == static_cast<std::uint8_t>(protocol::ReelState::kFault) ? 'F'
                                                                              : 'E';
        }
      }
      (void)std::snprintf(ev.text, sizeof(ev.text), "%s", t.c_str());
      (void)node_->write(dds::Topic::kSafetyEvent, &ev);
    }
  }
  HazardEvent e{};
  while (hazard_events_dds_.pop(e)) {
    cdli_msg_SafetyEvent ev{};
    ev.stamp_ns = e.stamp_ns;
    ev.seq = event_seq++;
    ev.source = 0;
    if (e.readmitted_reels != 0U) {
      ev.severity = 1;
      ev.platform = e.platform;
      const bool one = (e.readmitted_reels & (e.readmitted_reels - 1U)) == 0U;
      ev.reel = one ? static_cast<std::uint8_t>(__builtin_ctz(e.readmitted_reels)) : 255U;
      ev.code = kEventReelReadmitted;
      (void)std::snprintf(ev.text, sizeof(ev.text), "%s", describe_readmission(e).c_str());
      (void)node_->write(dds::Topic::kSafetyEvent, &ev);
      continue;
    }
    ev.severity = 2;
    ev.platform = e.platform;
    ev.reel = 255;
    ev.code = e.hazards;
    (void)std::snprintf(ev.text, sizeof(ev.text), "platform %u: hazards 0x%04x in %.9s: %.50s", e.platform, e.hazards,
                        control::to_string(static_cast<control::HostState>(e.host_state)), e.text.data());
    (void)node_->write(dds::Topic::kSafetyEvent, &ev);
  }
  if (tick % kStatsEvery == 0U) {
    rt::CycleSummary s;
    if (stats_->published(s)) {
      cdli_msg_BridgeStats bs{};
      bs.stamp_ns = rt::mono_ns();
      bs.cycles = s.cycles;
      bs.misses = s.misses;
      bs.skipped = s.skipped;
      bs.period_p50_us = static_cast<float>(s.period_p50_us);
      bs.period_p999_us = static_cast<float>(s.period_p999_us);
      bs.jitter_p999_us = static_cast<float>(s.jitter_p999_us);
      bs.compute_p50_us = static_cast<float>(s.compute_p50_us);
      bs.compute_p99_us = static_cast<float>(s.compute_p99_us);
      bs.compute_p999_us = static_cast<float>(s.compute_p999_us);
      bs.compute_max_us = static_cast<float>(s.compute_max_us);
      bs.dds_queue_drops = static_cast<std::uint32_t>(pub_platform_.drops() + pub_reels_.drops());
      bs.can_tx_errors = tx_failed_.load(std::memory_order_relaxed);
      for (const auto& plat : bus_rx_) {
        for (const RxSplit& x : plat) {
          bs.can_rx_rejects += x.errors;
          bs.can_rx_no_epoch += x.no_epoch;
          bs.can_rx_foreign += x.foreign;
        }
      }
      bs.rt_fifo = rt_report_.fifo ? 1U : 0U;
      bs.rt_memory_locked = rt_report_.memory_locked ? 1U : 0U;
      (void)node_->write(dds::Topic::kBridgeStats, &bs);
    }
  }
}

namespace {

const char* param_result_text(std::uint8_t r) {
  static constexpr std::array<const char*, 6> kText{
      "ok", "unknown parameter id", "out of range", "read-only", "storage error", "refused: the reel is not idle"};
  return r < kText.size() ? kText[r] : "unknown result";
}

}  // namespace

bool Bridge::param_request(const cdli_msg_Command& c, cdli_msg_CommandReply& rep) {
  rep.accepted = 0U;
  if (c.platform > 1U || c.node > 7U) {
    (void)std::snprintf(rep.text, sizeof(rep.text), "parameter ops need one platform (0|1) and node (0..7)");
    return false;
  }
  const std::uint8_t bus = static_cast<std::uint8_t>(c.platform * 2U + c.node / 4U);
  const auto op = static_cast<dds::CommandOp>(c.op);
  std::uint16_t id = 0U;
  if (op != dds::CommandOp::kParamSave) {
    const std::size_t len = strnlen(c.name, sizeof(c.name));
    const fw::ParamDesc* d = nullptr;
    for (const fw::ParamDesc& p : fw::kParamTable) {
      if (std::strlen(p.name) == len && std::strncmp(p.name, c.name, len) == 0) d = &p;
    }
    if (d == nullptr) {
      (void)std::snprintf(rep.text, sizeof(rep.text), "unknown parameter '%.31s'", c.name);
      return false;
    }
    id = d->id;
  }
  if (op == dds::CommandOp::kParamSet && !std::isfinite(c.value)) {
    (void)std::snprintf(rep.text, sizeof(rep.text), "the value must be finite");
    return false;
  }
  ParamPending* slot = nullptr;
  for (ParamPending& p : param_pending_) {
    if (!p.used) {
      slot = &p;
      break;
    }
  }
  if (slot == nullptr) {
    (void)std::snprintf(rep.text, sizeof(rep.text), "busy: 8 parameter requests are pending");
    return false;
  }
  // The bus's parameter port is opened on the first request and closed when idle: every port on
  // a UDP bus receives all of its frames, a cost the 1 kHz machine should not pay for a service
  // used now and then. A new port learns the reels' epochs from their heartbeats (10 Hz) first.
  if (!param_ports_[bus]) {
    can::OpenResult r = can::open_port(opt_.buses[bus]);
    if (!r.port) {
      (void)std::snprintf(rep.text, sizeof(rep.text), "parameter service unavailable: %.60s", r.error.c_str());
      return false;
    }
    const std::array<can::Filter, 2> f{can::Filter{0x600U, 0x7F8U}, can::Filter{0x720U, 0x7F8U}};
    (void)r.port->set_filters(f.data(), f.size());
    param_ports_[bus] = std::move(r.port);
    param_hb_[bus] = {};
    param_resp_[bus] = {};
  }
  const std::int64_t now = rt::mono_ns();
  param_last_use_ns_[bus] = now;
  *slot = ParamPending{};
  slot->used = true;
  slot->nonce = c.nonce;
  slot->bus = bus;
  slot->node = c.node;
  slot->op = static_cast<std::uint8_t>(op == dds::CommandOp::kParamGet   ? protocol::ParamOp::kGet
                                       : op == dds::CommandOp::kParamSet ? protocol::ParamOp::kSet
                                                                         : protocol::ParamOp::kSave);
  slot->id = id;
  slot->value = static_cast<float>(c.value);
  slot->deadline_ns = now + 700'000'000LL;
  return true;
}

void Bridge::param_poll(std::int64_t now_ns) {
  auto reply = [this](const ParamPending& p, bool ok, std::uint16_t code, double value, const char* text) {
    cdli_msg_CommandReply rep{};
    rep.nonce = p.nonce;
    rep.accepted = ok ? 1U : 0U;
    rep.code = code;
    rep.value = value;
    (void)std::snprintf(rep.text, sizeof(rep.text), "%s", text);
    (void)node_->write(dds::Topic::kCommandReply, &rep);
  };
  for (std::size_t b = 0; b < 4; ++b) {
    if (!param_ports_[b]) continue;
    can::Frame f;
    for (int k = 0; k < 256 && param_ports_[b]->receive(f) == can::PortStatus::kOk; ++k) {
      std::uint8_t node = 0U;
      if (f.id >= 0x600U && f.id < 0x608U) {
        protocol::NodeHeartbeat hb{};
        if (protocol::receive(f, param_hb_[b][f.id - 0x600U], param_rx_, hb, node)) {
          (void)param_resp_[b][f.id - 0x600U].announce_epoch(hb.epoch);
        }
      } else if (f.id >= 0x720U && f.id < 0x728U) {
        protocol::ParamResponse r{};
        if (!protocol::receive(f, param_resp_[b][f.id - 0x720U], param_rx_, r, node)) continue;
        for (ParamPending& p : param_pending_) {
          if (!p.used || !p.sent || p.bus != b || p.node != node || p.op != r.op ||
              (p.op != 3U && p.id != r.param_id)) {
            continue;
          }
          reply(p, r.result == 0U, r.result, static_cast<double>(r.value), param_result_text(r.result));
          p.used = false;
          param_last_use_ns_[b] = now_ns;
          break;
        }
      }
    }
  }
  for (ParamPending& p : param_pending_) {
    if (!p.used) continue;
    if (!p.sent && param_resp_[p.bus][p.node].epoch_known()) {
      protocol::ParamRequest m{};
      m.sender = static_cast<std::uint8_t>(protocol::Sender::kBridge);
      m.op = p.op;
      m.param_id = p.id;
      m.value = p.value;
      m.seq = param_seq_[p.bus][p.node]++;
      can::Frame f;
      if (!protocol::encode(m, p.node, epoch_, f).ok() || param_ports_[p.bus]->send(f) != can::PortStatus::kOk) {
        reply(p, false, 0U, 0.0, "the parameter request could not be sent");
        p.used = false;
        continue;
      }
      p.sent = true;
    }
    if (now_ns >= p.deadline_ns) {
      reply(p, false, 0U, 0.0, p.sent ? "no answer from the reel within 700 ms" : "no heartbeat from that reel");
      p.used = false;
    }
  }
  for (std::size_t b = 0; b < 4; ++b) {
    bool pending = false;
    for (const ParamPending& p : param_pending_) pending = pending || (p.used && p.bus == b);
    if (param_ports_[b] && !pending && now_ns - param_last_use_ns_[b] > 5'000'000'000LL) param_ports_[b].reset();
  }
}

}  // namespace cdli::bridge
