// SPDX-License-Identifier: Apache-2.0
// The 1 kHz cycle allocates nothing (global operator new and malloc counted around it); the
// VEM watchdog (30 ms, freeze, hold, one event); bumpless class switching; the DDS sample size
// with the real serializer, a loopback round trip and counted rejections.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <new>
#include <numbers>
#include <thread>

#include "alloc_counter.hpp"
#include "cdli/haptics/contact_dds.hpp"
#include "cdli/haptics/foot_cycle.hpp"
#include "cdli/haptics/washout.hpp"
#include "common.hpp"

using cdli::testing::g_allocs;
using cdli::testing::g_counting;

using namespace cdli::haptics;
using namespace cdli::haptics::testing;

TEST(Cycle, BothFeetAllocateNothing) {
  FootHaptics feet[2] = {FootHaptics(0), FootHaptics(1)};
  Washout wash;
  ContactSet s = sole_set(rigid_floor(), 0.002);
  PlatformState st;
  st.h_a_PF << 60.0, -20.0, -600.0, 5.0, -20.0, 2.0;
  const int n = std::getenv("CDLI_HAP_QUICK") != nullptr && std::atoi(std::getenv("CDLI_HAP_QUICK")) != 0 ? 200 : 2000;
  g_counting = true;
  for (int k = 0; k < n; ++k) {
    const double t = k * 1e-3;
    for (int f = 0; f < 2; ++f) {
      s.foot = static_cast<std::uint8_t>(f);
      s.seq = static_cast<std::uint32_t>(k);
      st.h_a_PF(0) = 60.0 * std::sin(0.01 * k) + (k > n / 2 ? 900.0 : 0.0);  // stick, then slip
      (void)feet[f].step(t, (k % 10 == 0 && k < 3 * n / 4) ? &s : nullptr, st, Vec6::Zero(), 1e-3);
    }
    (void)wash.step({WashoutFoot{{0.1, 0.1}, 600.0}, WashoutFoot{{-0.1, -0.1}, 0.0}}, 1e-3);
  }
  g_counting = false;
  EXPECT_EQ(g_allocs.load(), 0);
}

TEST(VemWatchdog, SilentVemHoldsAStandingPerson) {
  FootHaptics foot(0);
  ContactSet s = sole_set(rigid_floor(), 0.001);
  PlatformState st;
  st.h_a_PF(2) = -700.0;
  int events = 0;
  double frozen_at = -1.0;
  for (int k = 0; k < 1500; ++k) {
    const double t = k * 1e-3;
    const bool send = k < 200 && k % 10 == 0;  // the VEM dies after 0.2 s
    const FootCycleOutput& o = foot.step(t, send ? &s : nullptr, st, Vec6::Zero(), 1e-3);
    events += o.vem.raise ? 1 : 0;
    if (o.vem.freeze && frozen_at < 0.0) frozen_at = t;
    if (o.vem.freeze) {
      // The loaded DOFs stay in admittance: the normal direction is selected.
      EXPECT_GT(o.hybrid.Pi_eff(2, 2), 0.99) << t;
      EXPECT_TRUE(o.vem.hold_admittance);
    }
  }
  EXPECT_EQ(events, 1);
  EXPECT_NEAR(frozen_at, 0.190 + 0.031, 1.5e-3);  // last set at 0.19 s, > 30 ms later
  EXPECT_EQ(foot.watchdog().state(), VemState::kStopped);
  EXPECT_FALSE(foot.watchdog().reset(1.6));  // refused while the VEM is silent
}

namespace {
// A foot pushing 600 N on a rigid floor, 2 mm into it: the impedance and the admittance law
// differ by ~600 N in z; `adm` selects the sole's admittance DOFs (z and both tilts).
HybridInput pushing_on_the_floor(Vec6& adm) {
  HybridInput in;
  in.h_a_G(2) = -600.0;
  in.h_r_G(2) = 600.0;
  in.pose_err_G(2) = 0.002;
  adm << 0, 0, 1, 1, 1, 0;
  return in;
}
}  // namespace

TEST(Hybrid, ClassSwitchDoesNotMakeTheWrenchJump) {
  HybridController hc;
  Vec6 adm;
  HybridInput in = pushing_on_the_floor(adm);
  double max_step = 0.0, prev = 0.0;
  double max_step_back = 0.0;
  for (int k = 0; k < 600; ++k) {
    // impedance -> admittance at k = 200, and back to impedance at k = 400
    in.Pi_G = k < 200 || k >= 400 ? Mat6::Zero() : Mat6(adm.asDiagonal());
    const double fz = hc.step(in).h_o_ft_G(2);
    if (k > 150 && k < 390) max_step = std::max(max_step, std::abs(fz - prev));
    if (k >= 390) max_step_back = std::max(max_step_back, std::abs(fz - prev));
    prev = fz;
  }
  EXPECT_LT(max_step_back, 20.0);
  // Without transfer the output would jump by Kp*e + h_p - h_r ~ 600 N at k = 200.
  EXPECT_LT(max_step, 20.0);
  EXPECT_LE(hc.integral_pos().cwiseAbs().maxCoeff(), hc.gains().i_pos_max.maxCoeff());
}

// GIVEN a sole landing: null force with the foot barely pushing (14 N) WHEN on one cycle the
// selection switches the normal and both tilts to admittance and the floor's impact damping makes
// h_r jump to 227 N (the SIL walk's heel strike at 0.41 m/s) THEN h_o moves on that cycle only
// by the integrators' step, and afterwards by at most the transfer's release plus the blend's
// own progress. Hand computation of what it replaces: the
// impedance law alone gives h_r + kp (h_r + h_a) = 227 + 1.5 x 213 = 547 N on that cycle, 95 %
// of it rendered in the blend's first step (a 520 N jump; 186 N on a cable in the SIL).
TEST(Hybrid, GivenALandingWhoseImpactReactionJumpsOnTheSwitchCycleThenTheOutputDoesNotJump) {
  HybridController hc;
  const HybridGains& g = hc.gains();
  HybridInput in;
  in.h_a_G(2) = -14.0;
  double prev = 0.0;
  for (int k = 0; k < 50; ++k) prev = hc.step(in).h_o_ft_G(2);
  in.Pi_G.diagonal() << 0, 0, 1, 1, 1, 0;
  in.h_r_G(2) = 227.0;
  in.h_r_G(4) = 29.5;
  in.pose_err_G(2) = 0.0003;
  const double at_switch = hc.step(in).h_o_ft_G(2);
  // Only the integrators' own step of this cycle (in the 95 % still impedance, and the PID's).
  const double integrators = 0.95 * g.ki_wr(2) * 1e-3 * (227.0 - 14.0) + g.ki_pos(2) * 1e-3 * 0.0003;
  EXPECT_LE(std::abs(at_switch - prev), integrators + 1e-6);
  prev = at_switch;
  double worst = 0.0;
  for (int k = 0; k < 100; ++k) {
    const double fz = hc.step(in).h_o_ft_G(2);
    worst = std::max(worst, std::abs(fz - prev));
    prev = fz;
  }
  std::printf("[ figure   ] landing: largest per-cycle change of h_o,z after the switch %.1f N\n", worst);
  EXPECT_LE(worst, g.xfer_rate_N_s * 1e-3 + 5.0);
}

// GIVEN every DOF null force (a swing) THEN the force loop's P gain is kp_free; with one DOF in
// contact it is kp_wr (hand computation of one step from rest, integrator included).
TEST(Hybrid, InFreeSpaceTheForceLoopUsesItsFreeSpaceGain) {
  for (const bool free_space : {true, false}) {
    HybridController hc;
    const HybridGains& g = hc.gains();
    HybridInput in;
    in.h_a_G(0) = 10.0;
    in.free_space = free_space;
    const double kp = free_space ? g.kp_free(0) : g.kp_wr(0);
    EXPECT_NEAR(hc.step(in).h_o_ft_G(0), (kp + g.k_h) * 10.0 + g.ki_wr(0) * 1e-3 * 10.0, 1e-9) << free_space;
  }
  EXPECT_GT(HybridGains{}.kp_free(0), HybridGains{}.kp_wr(0));
}

TEST(Washout, KeepsTheWalkerNearTheCentre) {
  // A walker at 1.0 m/s over the ground (the gait's belt speed is 0.5-0.6 m/s; 1.0 is harder),
  // accelerating over 1 s, 0.55 s steps, alternating stance, on the loaded platform as a belt.
  Washout w;
  const double dt = 1e-3, step_T = 0.55, L = 0.55;
  double body = 0.0;
  std::array<double, 2> foot{0.1, -0.1};
  double worst_mean = 0.0, mean_acc = 0.0;
  int n = 0;
  for (int k = 0; k < 30000; ++k) {
    const double t = k * dt;
    const double speed = std::min(1.0, t);
    const int stance = static_cast<int>(t / step_T) % 2;
    WashoutFoot f[2];
    for (int i = 0; i < 2; ++i) {
      f[i].p_G = Eigen::Vector2d(foot[static_cast<std::size_t>(i)], 0.0);
      f[i].load_N = i == stance ? 650.0 : 0.0;
    }
    const WashoutOutput o = w.step({f[0], f[1]}, dt);
    // Stance foot: carried by its platform; body over it advances at the walking speed; swing
    // foot: moves with the body plus its swing toward the next step.
    const auto st = static_cast<std::size_t>(stance);
    foot[st] += o.v_cmd_G[st].x() * dt;
    body += (speed + o.v_cmd_G[st].x()) * dt;
    const double phase = std::fmod(t, step_T) / step_T;
    foot[1 - st] = body + (phase - 0.5) * L;
    mean_acc += body;
    ++n;
    if (n == 1100) {
      if (t > 5.0) worst_mean = std::max(worst_mean, std::abs(mean_acc / n));
      mean_acc = 0.0;
      n = 0;
    }
  }
  std::printf("washout: worst stride-mean walker offset %.3f m, accumulated world shift %.2f m\n", worst_mean,
              w.world_from_lab().translation().x());
  EXPECT_LT(worst_mean, 0.3);
  EXPECT_GT(w.world_from_lab().translation().x(), 20.0);  // the avatar walked on
}

// A walker turning at 0.5 rad/s (29 deg/s, a circle of 1.6 m) while walking at 0.8 m/s, 0.55 s
// steps, each foot placed turned ahead by half a step's turn. The yaw washout must keep both
// platforms within the +-15 deg yaw limit with a bounded angular acceleration, the walker near
// the centre, and world_from_lab must carry the avatar along the walker's own path: its heading
// and position match the path integrated independently from the walking speed and turn rate.
namespace {

struct TurnRun {
  double max_yaw_rad{0.0};
  double max_dw_rad_s2{0.0};
  double worst_mean_m{0.0};
  double turned_rad{0.0};
  double heading_err_rad{0.0};
  double pos_err_m{0.0};
};

TurnRun turning_walker(const WashoutConfig& cfg) {
  Washout w(cfg);
  const double dt = 1e-3, step_T = 0.55, L = 0.55, half_width = 0.1;
  using V2 = Eigen::Vector2d;
  auto dir = [](double a) { return V2(std::cos(a), std::sin(a)); };
  V2 body(0.0, 0.0);
  double psi_b = 0.0;  // the body's heading in the lab
  std::array<V2, 2> p{V2(0.0, half_width), V2(0.0, -half_width)};
  std::array<double, 2> yaw{0.0, 0.0};
  double heading_world = 0.0;  // the oracle: the walker's path in the world
  V2 pos_world(0.0, 0.0);
  double max_yaw = 0.0, max_dw = 0.0, w_prev = 0.0, worst_mean = 0.0, mean_acc = 0.0;
  int n = 0;
  // 30 s; 15 s under the sanitizers (the turn still reaches 6.5 rad).
  const bool quick = std::getenv("CDLI_HAP_QUICK") != nullptr && std::atoi(std::getenv("CDLI_HAP_QUICK")) != 0;
  const int steps = quick ? 15000 : 30000;
  for (int k = 0; k < steps; ++k) {
    const double t = k * dt;
    const double speed = 0.8 * std::min(1.0, t);
    const double turn = 0.5 * std::clamp((t - 1.0) / 2.0, 0.0, 1.0);
    const auto st = static_cast<std::size_t>(static_cast<int>(t / step_T) % 2);
    const std::size_t sw = 1 - st;
    std::array<WashoutFoot, 2> f{};
    for (std::size_t i = 0; i < 2; ++i) f[i] = WashoutFoot{p[i], i == st ? 650.0 : 0.0, yaw[i]};
    const WashoutOutput o = w.step(f, dt);
    max_dw = std::max(max_dw, std::abs(o.belt_yaw_rate_rad_s - w_prev) / dt);
    w_prev = o.belt_yaw_rate_rad_s;
    // The stance foot rides its platform; the body walks from it, carried with it.
    p[st] += o.v_cmd_G[st] * dt;
    yaw[st] += o.yaw_rate_cmd_rad_s[st] * dt;
    const V2 r = body - o.walker_G;
    const V2 carried = -o.belt_v_G + o.belt_yaw_rate_rad_s * V2(r.y(), -r.x());
    body += (speed * dir(psi_b) + carried) * dt;
    psi_b += (turn - o.belt_yaw_rate_rad_s) * dt;
    // The swing foot swings from behind to ahead of the body, turning from the stance foot's
    // yaw to half a step's turn ahead of the body.
    const double phase = std::fmod(t, step_T) / step_T;
    const double side = sw == 0 ? 1.0 : -1.0;
    p[sw] = body + (phase - 0.5) * L * dir(psi_b) + side * half_width * dir(psi_b + std::numbers::pi / 2.0);
    yaw[sw] = psi_b + (phase - 0.5) * turn * step_T;
    heading_world += turn * dt;
    pos_world += speed * dir(heading_world) * dt;
    max_yaw = std::max({max_yaw, std::abs(yaw[0]), std::abs(yaw[1])});
    mean_acc += body.norm();
    if (++n == 1100) {
      if (t > 5.0) worst_mean = std::max(worst_mean, mean_acc / n);
      mean_acc = 0.0;
      n = 0;
    }
  }
  const Eigen::Isometry3d& W = w.world_from_lab();
  const double yaw_W = std::atan2(W.linear()(1, 0), W.linear()(0, 0));
  const double heading_err = std::remainder(yaw_W + psi_b - heading_world, 2.0 * std::numbers::pi);
  const Vec3 avatar = W * Vec3(body.x(), body.y(), 0.0);
  const double pos_err = (avatar.head<2>() - pos_world).norm();
  return {max_yaw, max_dw, worst_mean, heading_world, heading_err, pos_err};
}

}  // namespace

TEST(Washout, TurningWalkerStaysWithinTheYawLimitAndTheAvatarTurns) {
  const WashoutConfig cfg;
  const TurnRun r = turning_walker(cfg);
  WashoutConfig no_yaw = cfg;
  no_yaw.yaw_stiffness_1_s2 = no_yaw.yaw_damping_1_s = 0.0;
  const TurnRun without = turning_walker(no_yaw);
  std::printf(
      "yaw washout, turning 0.5 rad/s at 0.8 m/s: max platform yaw %.1f deg (%.0f deg without yaw washout), max belt "
      "angular acceleration %.2f rad/s^2, worst stride-mean walker offset %.3f m; avatar turned %.1f rad, heading "
      "error %.2e rad, position error %.2e m\n",
      r.max_yaw_rad * 180.0 / std::numbers::pi, without.max_yaw_rad * 180.0 / std::numbers::pi, r.max_dw_rad_s2,
      r.worst_mean_m, r.turned_rad, r.heading_err_rad, r.pos_err_m);
  const double limit = 15.0 * std::numbers::pi / 180.0;
  EXPECT_GT(without.max_yaw_rad, limit);  // the turn leaves the platforms' range without it
  EXPECT_LT(r.max_yaw_rad, limit);
  EXPECT_LE(r.max_dw_rad_s2, cfg.yaw_accel_max_rad_s2 * (1.0 + 1e-9));
  EXPECT_LT(r.worst_mean_m, 0.3);
  EXPECT_GT(r.turned_rad, 6.0);
  EXPECT_LT(std::abs(r.heading_err_rad), 1e-6);
  EXPECT_LT(r.pos_err_m, 0.01);  // up to 22 m walked on a circle
}

TEST(ContactDds, SampleSizeAndLoopbackRoundTripWithRejections) {
  ContactSet s = sole_set(rigid_floor(), 0.001);
  s.count = 8;
  for (std::size_t i = 4; i < 8; ++i) s.points[i] = s.points[i - 4], s.points[i].q_PF.z() = 0.05;
  WireStorage ws;
  cdli_haptics_msg_ContactSet w;
  to_wire(s, ws, w);
  const std::uint32_t size = serialized_size(w);
  std::printf("ContactSet, 8 points: %u bytes serialized (XCDR2 with header)\n", size);
  EXPECT_LE(size, 512U);

  ContactDds pub, sub;
  std::string err;
  ASSERT_TRUE(pub.open(DDS_DOMAIN_DEFAULT, true, false, err)) << err;
  ASSERT_TRUE(sub.open(DDS_DOMAIN_DEFAULT, false, true, err)) << err;
  ASSERT_TRUE(pub.wait_matched(0, 5000));
  cdli_haptics_msg_Material mat{1, 0, 1e5F, 300.0F, 0.0F, 0.6F, 0.5F, 0.3F};
  cdli_haptics_msg_MaterialTable table{1, {1, 1, &mat, false}};
  ASSERT_TRUE(pub.write(table));
  ContactInbox left(0), right(1);
  for (int i = 0; i < 300 && sub.materials().count == 0; ++i) {
    (void)sub.poll(left, right);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_EQ(sub.materials().count, 1);
  s.count = 4;
  s.foot = 0;
  s.seq = 1;
  to_wire(s, ws, w);
  ws.n[2].z = std::nanf("");  // a NaN in a normal: rejected and counted
  ASSERT_TRUE(pub.write(w));
  s.seq = 2;
  to_wire(s, ws, w);
  ASSERT_TRUE(pub.write(w));
  ContactSet got;
  bool have = false;
  for (int i = 0; i < 300 && left.accepted() + left.rejected() < 2; ++i) {
    (void)sub.poll(left, right);
    have = left.take(got) || have;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  have = left.take(got) || have;
  EXPECT_EQ(left.rejected(Reject::kNonFinite), 1U);
  EXPECT_EQ(left.accepted(), 1U);
  ASSERT_TRUE(have);
  EXPECT_EQ(got.seq, 2U);
  EXPECT_EQ(got.count, 4);
  EXPECT_EQ(left.last_good().seq, 2U);
}

// Two CDLIs on one network and one domain: GIVEN a VEM publishing for machine "a" WHEN machine
// "b"'s host subscribes THEN it matches nothing and receives none of "a"'s sets, while "a"'s own
// host does (the partition "cdli/<machine>", as the other topics use).
TEST(ContactDds, AnotherMachinesPartitionSeesNoContacts) {
  ContactDds pub, sub_a, sub_b;
  std::string err;
  ASSERT_TRUE(pub.open(DDS_DOMAIN_DEFAULT, true, false, err, "a")) << err;
  ASSERT_TRUE(sub_b.open(DDS_DOMAIN_DEFAULT, false, true, err, "b")) << err;
  ASSERT_TRUE(sub_a.open(DDS_DOMAIN_DEFAULT, false, true, err, "a")) << err;
  EXPECT_EQ(pub.partition(), "cdli/a");
  ASSERT_TRUE(pub.wait_matched(0, 5000));
  cdli_haptics_msg_Material mat{1, 0, 1e5F, 300.0F, 0.0F, 0.6F, 0.5F, 0.3F};
  cdli_haptics_msg_MaterialTable table{1, {1, 1, &mat, false}};
  ASSERT_TRUE(pub.write(table));
  ContactInbox la(0), ra(1), lb(0), rb(1);
  ContactSet s = sole_set(rigid_floor(), 0.001);
  s.foot = 0;
  WireStorage ws;
  cdli_haptics_msg_ContactSet w;
  for (int i = 0; i < 300 && la.accepted() == 0; ++i) {
    s.seq = static_cast<std::uint32_t>(i + 1);
    to_wire(s, ws, w);
    ASSERT_TRUE(pub.write(w));
    (void)sub_a.poll(la, ra);
    (void)sub_b.poll(lb, rb);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  for (int i = 0; i < 10; ++i) {
    (void)sub_b.poll(lb, rb);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_GT(la.accepted(), 0U);
  EXPECT_EQ(lb.accepted() + lb.rejected(), 0U);
  EXPECT_EQ(sub_b.materials().count, 0);
}

TEST(ContactSet, ValidationRejectsAndCounts) {
  MaterialTable mt;
  ASSERT_TRUE(mt.put(rigid_floor()));
  ContactSet s = sole_set(rigid_floor(), 0.001);
  s.seq = 5;
  WireStorage ws;
  cdli_haptics_msg_ContactSet w;
  ContactInbox inbox(0);
  to_wire(s, ws, w);
  EXPECT_EQ(inbox.offer(w, mt), Reject::kNone);
  w.seq = 6;
  ws.n[0] = {0.0F, 0.0F, 2.0F};
  EXPECT_EQ(inbox.offer(w, mt), Reject::kBadNormal);
  to_wire(s, ws, w);
  w.seq = 6;
  w.penetrations_m._length = 3;
  EXPECT_EQ(inbox.offer(w, mt), Reject::kSizeMismatch);
  to_wire(s, ws, w);
  w.seq = 5;
  EXPECT_EQ(inbox.offer(w, mt), Reject::kStale);
  to_wire(s, ws, w);
  w.seq = 7;
  w.material_id = 99;
  EXPECT_EQ(inbox.offer(w, mt), Reject::kUnknownMaterial);
  to_wire(s, ws, w);
  w.seq = 8;
  w.points_PF._length = 9;
  EXPECT_EQ(inbox.offer(w, mt), Reject::kTooMany);
  EXPECT_EQ(inbox.rejected(), 5U);
  EXPECT_EQ(inbox.last_good().seq, 5U);  // the last good set is kept
  // A gap within the VEM's contact margin is a negative penetration; beyond max_gap_m it is bad.
  ContactSet gap = sole_set(rigid_floor(), -0.01);
  gap.seq = 9;
  to_wire(gap, ws, w);
  EXPECT_EQ(inbox.offer(w, mt), Reject::kNone);
  gap = sole_set(rigid_floor(), -0.06);
  gap.seq = 10;
  to_wire(gap, ws, w);
  EXPECT_EQ(inbox.offer(w, mt), Reject::kBadPenetration);
}

// A restarted VEM counts seq from 0 again. GIVEN a stream that reached seq 50, WHEN the VEM
// restarts (seq 0, 1, 2, ... with stamps after the last good one) THEN the first sets are held
// and counted, the third consistent one is adopted, the stream flows again and the restart is
// counted; an old set delayed in the network (old seq, old stamp) stays stale; a second
// publisher interleaved with a live stream is never adopted.
TEST(ContactSet, VemRestartIsAdoptedAfterConsistentSetsNotAReorderedOne) {
  MaterialTable mt;
  ASSERT_TRUE(mt.put(rigid_floor()));
  ContactSet s = sole_set(rigid_floor(), 0.001);
  WireStorage ws;
  cdli_haptics_msg_ContactSet w;
  ContactInbox inbox(0);
  auto offer = [&](std::uint32_t seq, std::int64_t stamp_ns) {
    s.seq = seq;
    s.stamp_ns = stamp_ns;
    to_wire(s, ws, w);
    return inbox.offer(w, mt);
  };
  const std::int64_t ms = 1000000;
  for (std::uint32_t q = 1; q <= 50; ++q) ASSERT_EQ(offer(q, q * 10 * ms), Reject::kNone);
  EXPECT_EQ(offer(40, 400 * ms), Reject::kStale);  // reordered: old seq, old stamp
  // The VEM restarts 300 ms after its last set.
  EXPECT_EQ(offer(0, 800 * ms), Reject::kRestartPending);
  EXPECT_EQ(offer(1, 810 * ms), Reject::kRestartPending);
  EXPECT_EQ(offer(2, 820 * ms), Reject::kNone);
  EXPECT_EQ(inbox.restarts(), 1U);
  EXPECT_EQ(inbox.rejected(Reject::kRestartPending), 2U);
  EXPECT_EQ(inbox.last_good().seq, 2U);
  ContactSet got;
  ASSERT_TRUE(inbox.take(got));
  EXPECT_EQ(got.seq, 2U);
  EXPECT_EQ(offer(3, 830 * ms), Reject::kNone);    // and it flows
  EXPECT_EQ(offer(49, 500 * ms), Reject::kStale);  // the dead stream's late set: older stamp

  // A second publisher counting from 0 while the first one is alive: every accepted set of the
  // live stream breaks the candidate run, so the intruder is never adopted.
  ContactInbox live(0);
  auto offer_to = [&](ContactInbox& box, std::uint32_t seq, std::int64_t stamp_ns) {
    s.seq = seq;
    s.stamp_ns = stamp_ns;
    to_wire(s, ws, w);
    return box.offer(w, mt);
  };
  ASSERT_EQ(offer_to(live, 100, 1000 * ms), Reject::kNone);
  for (int k = 1; k <= 20; ++k) {
    const std::int64_t t = (1000 + 10 * k) * ms;
    EXPECT_EQ(offer_to(live, static_cast<std::uint32_t>(k), t), Reject::kRestartPending);
    EXPECT_EQ(offer_to(live, static_cast<std::uint32_t>(100 + k), t + ms), Reject::kNone);
  }
  EXPECT_EQ(live.restarts(), 0U);
  EXPECT_EQ(live.last_good().seq, 120U);
}

// End to end: the VEM dies while a person stands, the watchdog freezes and holds, the VEM
// restarts from seq 0, the inbox adopts the new stream and the operator's reset is accepted.
TEST(VemWatchdog, RestartedVemIsAdoptedAndTheResetAccepted) {
  MaterialTable mt;
  ASSERT_TRUE(mt.put(rigid_floor()));
  ContactSet s = sole_set(rigid_floor(), 0.001);
  WireStorage ws;
  cdli_haptics_msg_ContactSet w;
  ContactInbox inbox(0);
  FootHaptics foot(0);
  PlatformState st;
  st.h_a_PF(2) = -700.0;
  std::uint32_t seq = 0;
  bool reset_done = false;
  for (int k = 0; k < 1000; ++k) {
    const double t = k * 1e-3;
    if (k % 10 == 0 && (k < 200 || k >= 500)) {  // dead from 0.2 s to 0.5 s, then restarted
      if (k == 500) seq = 0;
      s.seq = seq++;
      s.stamp_ns = static_cast<std::int64_t>(k) * 1000000;
      to_wire(s, ws, w);
      (void)inbox.offer(w, mt);
    }
    ContactSet got;
    const bool fresh = inbox.take(got);
    const FootCycleOutput& o = foot.step(t, fresh ? &got : nullptr, st, Vec6::Zero(), 1e-3);
    if (k == 400) {
      EXPECT_TRUE(o.vem.freeze && o.vem.hold_admittance);
    }
    if (k == 515) {
      EXPECT_FALSE(foot.watchdog().reset(t));  // restart not confirmed yet
    }
    if (k == 530 && !reset_done) reset_done = foot.watchdog().reset(t);
  }
  EXPECT_EQ(inbox.restarts(), 1U);
  EXPECT_TRUE(reset_done);
  EXPECT_EQ(foot.watchdog().state(), VemState::kLive);
  EXPECT_EQ(inbox.last_good().seq, 49U);  // 50 sets of the new stream, the first two held
}

// GIVEN a selection held in G_PF (z, roll, pitch in admittance) on a platform that yaws 1 mrad per
// cycle THEN Pi_G changes every cycle but that is no class switch: no blend, no transfer; a real
// switch (the selection itself) blends.
TEST(Hybrid, GivenARotatingPlatformWhenItsSelectionIsUnchangedThenNoBlendRestarts) {
  HybridController hc;
  HybridInput in;
  Vec6 s;
  s << 0, 0, 1, 1, 1, 0;
  int blending = 0;
  for (int k = 0; k < 200; ++k) {
    const Mat3 Q = Eigen::AngleAxisd(1e-3 * k, Vec3::UnitZ()).toRotationMatrix();
    const Mat6 Qo = block_rotation(Q);
    in.Pi_G = Qo * Mat6(s.asDiagonal()) * Qo.transpose();
    in.Q = Q;
    blending += hc.step(in).blending ? 1 : 0;
  }
  EXPECT_EQ(blending, 0);
  in.Pi_G.setZero();  // the foot lifts: all null force
  EXPECT_TRUE(hc.step(in).blending);
}

// GIVEN admittance on z with a 1 mm penetration, a 500 N push and a penetration wrench of 999 N
// THEN the output is the PID on the pose error plus the measured action fed forward (hand
// computed); the penetration wrench enters with adm_h_p_scale (0 shipped, 1 the seed's law).
TEST(Hybrid, AdmittanceFeedsTheMeasuredActionForwardNotThePenetrationWrench) {
  for (const double hp_scale : {0.0, 1.0}) {
    HybridGains g;
    g.adm_h_p_scale = hp_scale;
    HybridController hc(g);
    HybridInput in;
    in.Pi_G(2, 2) = 1.0;
    in.pose_err_G(2) = 1e-3;
    in.h_a_G(2) = -500.0;
    in.h_p_G(2) = 999.0;
    in.h_r_G(2) = 999.0;
    in.dt_s = 1e-3;
    const double fz = hc.step(in).h_o_ft_G(2);
    const double want =
        g.kp_pos(2) * 1e-3 + g.ki_pos(2) * 1e-3 * 1e-3 + hp_scale * 999.0 + g.adm_action_ff * 500.0 + g.k_h * -500.0;
    EXPECT_NEAR(fz, want, 1e-9) << "h_p scale " << hp_scale;
  }
}

// GIVEN null force pushing the plate down with the foot (h_o = (kp_wr + k_h) h_a) WHEN the
// selection switches to admittance THEN the output leaves the null-force value by at most the
// transfer rate per cycle (plus the PID's own change) and reaches the admittance law: the
// transferred difference is released, not left in the PID integrator.
TEST(Hybrid, GivenASwitchIntoAdmittanceThenTheTransferIsReleasedAtItsBoundedRate) {
  HybridGains g;
  g.blend_s = 1e-3;  // isolate the transfer from the blend
  HybridController hc(g);
  HybridInput in;
  in.h_a_G(2) = -400.0;
  in.dt_s = 1e-3;
  double prev = hc.step(in).h_o_ft_G(2);
  EXPECT_NEAR(prev, (g.kp_wr(2) + g.k_h) * -400.0 + g.ki_wr(2) * 1e-3 * -400.0, 1e-9);
  in.Pi_G(2, 2) = 1.0;
  double max_step = 0.0;
  double fz = prev;
  for (int k = 0; k < 200; ++k) {
    fz = hc.step(in).h_o_ft_G(2);
    if (k > 0) max_step = std::max(max_step, std::abs(fz - prev));
    prev = fz;
  }
  EXPECT_LE(max_step, g.xfer_rate_N_s * 1e-3 + 1e-9);
  // Admittance at zero pose error: the action fed forward, less the anti-stick share.
  EXPECT_NEAR(fz, g.adm_action_ff * 400.0 + g.k_h * -400.0, 1e-9);
}

// GIVEN a foot pushing 500 N on a rigid floor (mu_s 0.6) WHEN the platform is moved 2 mm in x
// from where the contact began THEN the stick proxy pulls it back with kp x 2 mm (hand computed);
// moved 0.2 m the spring would exceed the cone: the force is mu_s x push and the anchor is
// dragged along (sliding), so that moving back 1 mm only relaxes the spring by kp x 1 mm.
TEST(Stick, StaticFrictionHoldsTheSoleWithinTheConeAndSlidesBeyondIt) {
  FootCycleConfig cfg;
  FootHaptics foot(0, cfg);
  ContactSet s = sole_set(rigid_floor(), 0.0, 4);
  s.foot = 0;
  s.seq = 1;
  PlatformState st;
  st.h_a_PF(2) = -500.0;
  const double dt = 1e-3;
  (void)foot.step(0.0, &s, st, Vec6::Zero(), dt);
  st.p_G.x() = 0.002;
  const FootCycleOutput& o = foot.step(dt, nullptr, st, Vec6::Zero(), dt);
  ASSERT_TRUE(o.selection.pushing);
  EXPECT_NEAR(o.h_stick_G(0), -cfg.stick.kp(0) * 0.002, 1e-9);
  EXPECT_FALSE(o.sliding);
  st.p_G.x() = 0.2;
  const FootCycleOutput& o2 = foot.step(2 * dt, nullptr, st, Vec6::Zero(), dt);
  EXPECT_TRUE(o2.sliding);
  EXPECT_NEAR(o2.h_stick_G.head<3>().norm(), rigid_floor().mu_s * 500.0, 1e-9);
  st.p_G.x() = 0.199;
  const FootCycleOutput& o3 = foot.step(3 * dt, nullptr, st, Vec6::Zero(), dt);
  EXPECT_FALSE(o3.sliding);
  EXPECT_NEAR(o3.h_stick_G(0), -(rigid_floor().mu_s * 500.0 - cfg.stick.kp(0) * 0.001), 1e-6);
}

namespace {
// One cycle of a foot whose leg pulls up 30 N (it decelerates the landing foot) over a sole set
// at `depth_m`, the platform moving along z at `vz`: does the selection count it as a push?
bool pushes_when_landing(double depth_m, double vz) {
  FootHaptics foot(0);
  ContactSet s = sole_set(rigid_floor(), depth_m);
  s.seq = 1;
  PlatformState st;
  st.v_G = Vec3(0.0, 0.0, vz);
  st.h_a_PF(2) = 30.0;  // the foot's action on the platform: upward, a pull
  return foot.step(0.0, &s, st, Vec6::Zero(), 1e-3).selection.pushing;
}
}  // namespace

// GIVEN a sole touching a rigid floor while its leg still pulls (negative push) WHEN it moves
// into the floor THEN it counts as pushing (admittance on the normal at the impact, not the
// floor's stiffness rendered in impedance behind the loop delay); at rest, or still in the
// VEM's contact margin, the push rule alone decides (not pushing).
TEST(Geometry, AnImpactCountsAsAPushOnlyWhenTouchingAndMovingIn) {
  EXPECT_TRUE(pushes_when_landing(0.001, -0.5));
  EXPECT_TRUE(pushes_when_landing(0.0, -0.06));     // just above approach_enter_m_s
  EXPECT_FALSE(pushes_when_landing(0.0, -0.04));    // just below it
  EXPECT_FALSE(pushes_when_landing(0.001, 0.0));    // at rest: the pull lifts the foot
  EXPECT_FALSE(pushes_when_landing(0.001, 0.5));    // leaving the floor
  EXPECT_FALSE(pushes_when_landing(-0.004, -0.5));  // 4 mm above: still in the margin
}

// GIVEN a foot pushing 200 N on a sole set still in the VEM's margin (5 mm above the floor) WHEN
// the selection runs THEN it is no push (the foot falls onto the floor under null-force control,
// not held in the air in admittance); touching, it is. Once pushing, a gap inside release_gap_m
// (a foot thrown up a few mm by its impact, or a late VEM's stale gap) keeps the push; past it,
// or with a NaN depth, the push ends.
TEST(Geometry, AFootPushesOnlyOnceItTouchesAndTheReleaseHasHysteresis) {
  {
    FootHaptics foot(0);
    ContactSet s = sole_set(rigid_floor(), -0.005);
    s.seq = 1;
    PlatformState st;
    st.h_a_PF(2) = -200.0;
    EXPECT_FALSE(foot.step(0.0, &s, st, Vec6::Zero(), 1e-3).selection.pushing);
    ContactSet t = sole_set(rigid_floor(), 0.0005);
    t.seq = 2;
    EXPECT_TRUE(foot.step(1e-3, &t, st, Vec6::Zero(), 1e-3).selection.pushing);
  }
  ContactGeometry g;
  const Contacts c = to_contacts(sole_set(rigid_floor()));
  Wrench push = Wrench::Zero();
  push(2) = -200.0;
  const Mat3 I = Mat3::Identity();
  const double rel = g.config().release_gap_m;
  EXPECT_FALSE(g.select(c, rigid_floor(), push, I, false, -0.001).pushing);  // 1 mm above: not yet
  EXPECT_TRUE(g.select(c, rigid_floor(), push, I, false, 0.0).pushing);      // touching
  EXPECT_TRUE(g.select(c, rigid_floor(), push, I, false, -0.9 * rel).pushing);
  EXPECT_FALSE(g.select(c, rigid_floor(), push, I, false, -1.1 * rel).pushing);
  EXPECT_FALSE(g.select(c, rigid_floor(), push, I, false, -0.001).pushing);  // must touch again
  EXPECT_TRUE(g.select(c, rigid_floor(), push, I, false, 0.002).pushing);
  EXPECT_FALSE(g.select(c, rigid_floor(), push, I, false, std::nan("")).pushing);
  EXPECT_TRUE(g.select(c, rigid_floor(), push, I).pushing);  // no depth given: touching
}

// GIVEN a stance sole stuck to the floor (a 3 mm stretch of the static-friction spring, 500 N of
// push) carried back by the washout's belt at 0.8 m/s, the platform exactly at the belt's twist
// WHEN the cycles run THEN the passivity observer leaves the output alone: the virtual floor
// moves with the belt, so the port's power in the virtual world is zero, while in the lab the
// same force and velocity would show it delivering over 10 W, which an observer on the lab
// twist damps (the platform then drags behind the belt, the spring stretches to the cone). The
// oracle is the same foot without the observer.
TEST(Passivity, TheObserverJudgesTheStanceFootInTheVirtualWorldNotInTheLab) {
  FootCycleConfig on;
  FootCycleConfig off;
  off.passivity_on = false;
  FootHaptics a(0, on);
  FootHaptics b(0, off);
  Vec6 belt = Vec6::Zero();
  belt(0) = -0.8;
  PlatformState st;
  st.h_a_PF(2) = -500.0;
  const double dt = 1e-3;
  double lab_power_W = 0.0;
  std::uint32_t seq = 0;
  for (int k = 0; k < 300; ++k) {
    const double t = k * dt;
    ContactSet s = sole_set(rigid_floor(), 0.0005);
    s.seq = ++seq;
    const ContactSet* sp = k % 10 == 0 ? &s : nullptr;
    if (k == 1) st.p_G.x() += 0.003;  // the anchor is set at k = 0: a 3 mm stretch from now on
    st.v_G = belt.head<3>();
    const FootCycleOutput oa = a.step(t, sp, st, belt, dt);
    const FootCycleOutput ob = b.step(t, sp, st, belt, dt);
    ASSERT_TRUE(oa.selection.pushing);
    ASSERT_LT((oa.h_o_cm_G - ob.h_o_cm_G).norm(), 1e-9 * (1.0 + ob.h_o_cm_G.norm())) << "k " << k;
    if (k > 10) lab_power_W = std::max(lab_power_W, oa.hybrid.h_o_ft_G.head<3>().dot(st.v_G));
    st.p_G += st.v_G * dt;
  }
  EXPECT_GT(lab_power_W, 10.0);
}

// The option blend_into_admittance = false: directions entering admittance take it in the switch
// cycle (no blend rendering the impedance law there), and the transfer term still keeps the
// output continuous: each step is at most its release rate (20 N per 1 ms) plus the PD's change.
TEST(Hybrid, WithoutTheBlendIntoAdmittanceTheSwitchIsImmediateAndStillContinuous) {
  HybridGains gains;
  gains.blend_into_admittance = false;
  HybridController hc(gains);
  Vec6 adm;
  HybridInput in = pushing_on_the_floor(adm);
  double max_step = 0.0, prev = 0.0;
  for (int k = 0; k < 400; ++k) {
    in.Pi_G = k < 200 ? Mat6::Zero() : Mat6(adm.asDiagonal());
    const HybridOutput o = hc.step(in);
    if (k == 200) {
      EXPECT_DOUBLE_EQ(o.Pi_eff(2, 2), 1.0);
    }
    if (k > 150) max_step = std::max(max_step, std::abs(o.h_o_ft_G(2) - prev));
    prev = o.h_o_ft_G(2);
  }
  EXPECT_LT(max_step, gains.xfer_rate_N_s * 1e-3 + 5.0);
}

// GIVEN a heel-first landing: two contact points on the heel line (case 2), 2 mm into a rigid
// floor, the sole moving in at 1 m/s WHEN the foot cycle renders the floor THEN the reaction's
// moment about the F/T origin in the free rotation (about the line, y here) is not rendered: the
// reaction acts in the directions the contact constrains (Pi_o, (9)) only. The HDR's reaction
// does carry that moment (0.13 m times its normal force), so the check can fail.
TEST(Geometry, ALineContactsReactionIsNotRenderedInTheFreeRotationAboutTheLine) {
  FootHaptics foot(0);
  ContactSet s = sole_set(rigid_floor(), 0.002);
  s.points[0] = s.points[2];  // the heel corners (-0.13, -+0.05)
  s.points[1] = s.points[3];
  s.count = 2;
  s.seq = 1;
  PlatformState st;
  st.v_G = Vec3(0.0, 0.0, -1.0);
  const FootCycleOutput& o = foot.step(0.0, &s, st, Vec6::Zero(), 1e-3);
  ASSERT_EQ(o.selection.contact_case, 2);
  ASSERT_TRUE(o.selection.pushing);                             // the impact counts as a push
  EXPECT_GT(std::abs(o.hdr.h_r_PF(4)), 10.0);                   // the reaction's moment about y
  EXPECT_EQ(o.selection.classes[3], ControlClass::kNullForce);  // rotation about x_c, the line
  EXPECT_LT(std::abs(o.hybrid.h_o_ft_G(4)), 1.0);
}
