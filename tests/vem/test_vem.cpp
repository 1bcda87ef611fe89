// SPDX-License-Identifier: Apache-2.0
// The publishing logic: one full sample then heartbeats (<= 10 ms) for a still foot, the
// deadband thresholds against a hand-run reference, empty sets, the avatar transform, rejected
// inputs, the byte budget, every sample accepted by the host's validation, no allocation in
// step, determinism.
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <new>
#include <random>
#include <thread>
#include <vector>

#include "ContactSet.h"
#include "alloc_counter.hpp"
#include "cdli/haptics/contact_dds.hpp"
#include "cdli/vem/pose_source.hpp"
#include "common.hpp"

using cdli::testing::g_allocs;
using cdli::testing::g_counting;

using namespace cdli::vem;
using namespace cdli::vem::testing;
using cdli::haptics::ContactSet;

namespace {

constexpr std::int64_t kMs = 1'000'000;
const Eigen::Isometry3d kI = Eigen::Isometry3d::Identity();

std::array<Eigen::Isometry3d, 2> feet(const Eigen::Isometry3d& left, const Eigen::Isometry3d& right) {
  return {left, right};
}

// The right foot parked in the air, far from everything, in tests about the left one.
const Eigen::Isometry3d kAir = pose(Vec3(0.0, -0.3, 1.0));

bool same_points(const ContactSet& a, const ContactSet& b) {
  if (a.count != b.count || a.object_id != b.object_id || a.material.id != b.material.id) return false;
  for (int i = 0; i < a.count; ++i) {
    const auto& p = a.points[static_cast<std::size_t>(i)];
    const auto& q = b.points[static_cast<std::size_t>(i)];
    if (p.q_PF != q.q_PF || p.n_PF != q.n_PF || p.t_PF != q.t_PF || p.penetration_m != q.penetration_m) return false;
  }
  return true;
}

}  // namespace

// GIVEN a still foot on the floor, queried at 200 Hz for 1 s THEN one full sample, then a
// heartbeat every 10 ms carrying the same points and the same stamp (the query they come from),
// a refresh (full, new stamp) every 100 ms, seq +1 per sample, and nothing in between.
TEST(Vem, StillFootSendsOneFullSampleThenHeartbeats) {
  for (const std::int64_t hold_ns : {std::int64_t{100} * kMs, std::int64_t{1'000'000} * kMs}) {
    VemConfig cfg;
    cfg.max_hold_ns = hold_ns;
    Vem vem(shipped("floor.yaml"), cfg);
    ASSERT_EQ(vem.period_ns(), 5 * kMs);
    const Eigen::Isometry3d X = pose(Vec3(0.2, 0.15, -0.001));
    ContactSet last_full;
    std::int64_t last_sample = -1;
    std::uint32_t seq = 0;
    int fulls = 0;
    int beats = 0;
    std::int64_t repeats = 0;
    for (int k = 0; k < 200; ++k) {
      const std::int64_t t = k * 5 * kMs;
      const VemOutput& o = vem.step(t, feet(X, kAir), kI);
      if (!o.send[0]) {
        EXPECT_EQ(o.kind[0], SampleKind::kNone);
        EXPECT_LT(t - last_sample, 10 * kMs);
        continue;
      }
      const ContactSet& s = o.set[0];
      EXPECT_EQ(s.seq, ++seq);
      EXPECT_EQ(s.foot, 0);
      if (last_sample >= 0) {
        EXPECT_LE(t - last_sample, 10 * kMs);
      }
      last_sample = t;
      if (o.kind[0] == SampleKind::kFull) {
        ++fulls;
        EXPECT_EQ(s.stamp_ns, t);
        EXPECT_EQ(s.count, 4);
        if (fulls > 1) {
          EXPECT_TRUE(same_points(s, last_full));
        }
        last_full = s;
        repeats = 0;
      } else {
        ASSERT_EQ(o.kind[0], SampleKind::kHeartbeat);
        ++beats;
        EXPECT_TRUE(same_points(s, last_full));
        EXPECT_EQ(s.stamp_ns, last_full.stamp_ns + (++repeats));  // the query's time, +1 ns per repeat
      }
    }
    // 1 s: samples at 0, 10, ..., 990 ms; fulls at 0, 100, ..., 900 ms with the 100 ms refresh.
    const int want_full = hold_ns == 100 * kMs ? 10 : 1;
    EXPECT_EQ(fulls, want_full);
    EXPECT_EQ(beats, 100 - want_full);
    EXPECT_EQ(vem.stats().quiet[0], 100U);
  }
}

// Irregular queries (4-5 ms apart, never later than the period): still a sample every <= 10 ms.
TEST(Vem, HeartbeatHoldsUnderQueryJitter) {
  Vem vem(shipped("floor.yaml"));
  std::mt19937 rng(3);
  std::uniform_int_distribution<std::int64_t> gap(4 * kMs, 5 * kMs);
  std::int64_t t = 0;
  std::array<std::int64_t, 2> last{};
  std::int64_t worst = 0;
  for (int k = 0; k < 2000; ++k) {
    const VemOutput& o = vem.step(t, feet(pose(Vec3(0, 0.15, -0.001)), kAir), kI);
    for (std::size_t f = 0; f < 2; ++f) {  // the right foot in the air: empty sets, same rule
      if (o.send[f]) {
        worst = std::max(worst, t - last[f]);
        last[f] = t;
      }
    }
    t += gap(rng);
  }
  EXPECT_LE(worst, 10 * kMs);
  EXPECT_GT(vem.stats().quiet[0], 200U);  // the deadband does drop queries
}

// GIVEN a foot sinking 0.1 mm per query THEN a full sample exactly when the penetration moved
// more than 0.5 mm from the last full one (a hand-run reference of the rule).
TEST(Vem, PenetrationDeadband) {
  VemConfig cfg;
  cfg.max_hold_ns = std::int64_t{1'000'000} * kMs;
  Vem vem(shipped("floor.yaml"), cfg);
  double sent_b = -1.0;
  int fulls = 0;
  for (int k = 0; k < 60; ++k) {
    const double b = 0.0002 + 1.1e-4 * k;  // 5 steps are 0.55 mm, 4 are 0.44: off the threshold
    const VemOutput& o = vem.step(k * 5 * kMs, feet(pose(Vec3(0, 0.15, -b)), kAir), kI);
    const bool want_full = sent_b < 0.0 || std::abs(b - sent_b) > cfg.deadband.penetration_m;
    EXPECT_EQ(o.kind[0] == SampleKind::kFull, want_full) << k;
    if (want_full) {
      sent_b = b;
      ++fulls;
      EXPECT_NEAR(o.set[0].points[0].penetration_m, b, 1e-9);
    }
  }
  EXPECT_EQ(fulls, 12);  // k = 0, 5, ..., 55
}

// GIVEN a foot sliding 0.5 mm per query over a stair nosing THEN the edge points move in G_PF and
// a full sample goes out each time they moved beyond 2 mm; sliding on the flat tread sends none.
TEST(Vem, PositionDeadbandAtAStairEdge) {
  VemConfig cfg;
  cfg.max_hold_ns = std::int64_t{1'000'000} * kMs;
  Vem vem(shipped("demo.yaml"), cfg);
  int fulls = 0;
  double sent_x = 0.0;
  for (int k = 0; k < 40; ++k) {
    const double cx = 22.05 + 0.00045 * k;  // heel over the nosing, moving onto the tread
    const VemOutput& o = vem.step(k * 5 * kMs, feet(pose(Vec3(cx, 0.15, 0.149)), kAir), kI);
    const double edge_PF = 22.0 - cx;
    const bool want = k == 0 || std::abs(edge_PF - sent_x) > cfg.deadband.position_m;
    EXPECT_EQ(o.kind[0] == SampleKind::kFull, want) << k;
    if (want) {
      sent_x = edge_PF;
      ++fulls;
    }
  }
  EXPECT_EQ(fulls, 8);  // k = 0, 5, ..., 35: 2.25 mm is the first move beyond 2 mm
  // Fully on the tread, sliding (the points stay at the sole's corners in G_PF): no full.
  Vem flat(shipped("demo.yaml"), cfg);
  for (int k = 0; k < 40; ++k) {
    const VemOutput& o = flat.step(k * 5 * kMs, feet(pose(Vec3(22.2 + 0.001 * k, 0.15, 0.149)), kAir), kI);
    EXPECT_EQ(o.kind[0] == SampleKind::kFull, k == 0) << k;
  }
}

TEST(Vem, FootInTheAirSendsEmptySetsWithAKnownMaterial) {
  Vem vem(shipped("mat.yaml"));
  const VemOutput& o = vem.step(0, feet(kAir, kAir), kI);
  for (int f = 0; f < 2; ++f) {
    ASSERT_TRUE(o.send[static_cast<std::size_t>(f)]);
    const ContactSet& s = o.set[static_cast<std::size_t>(f)];
    EXPECT_EQ(s.count, 0);
    EXPECT_EQ(s.object_id, 0U);
    EXPECT_NE(vem.materials().find(s.material.id), nullptr);
    EXPECT_EQ(o.bytes[static_cast<std::size_t>(f)], vem.sample_bytes(0));
  }
}

// GIVEN the same world pose reached through different avatar transforms THEN the same set; and a
// stance foot held still in the world while its platform washes back and the avatar moves on
// sends heartbeats only.
TEST(Vem, AvatarTransformMovesContactsConsistently) {
  Vem a(shipped("demo.yaml"));
  Vem b(shipped("demo.yaml"));
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < 40; ++k) {
    const Eigen::Isometry3d world =
        pose(Vec3(22.3 + 0.2 * u(rng), 0.1 * u(rng), 0.148), rpy_rad(0.01 * u(rng), 0.0, 0.3 * u(rng)));
    Eigen::Isometry3d W = pose(Vec3(20.0 + u(rng), 0.2 * u(rng), 0.0), rpy_rad(0, 0, 0.5 * u(rng)));
    const Eigen::Isometry3d lab = W.inverse() * world;
    const VemOutput& oa = a.step(k * 20 * kMs, feet(world, kAir), kI);
    const VemOutput& ob = b.step(k * 20 * kMs, feet(lab, kAir), W);
    ASSERT_TRUE(oa.send[0] && ob.send[0]);
    ASSERT_EQ(oa.set[0].count, ob.set[0].count);
    ASSERT_GT(oa.set[0].count, 0);
    // The same points, in whatever order (ties of depth and radius are broken by rounding).
    for (int i = 0; i < oa.set[0].count; ++i) {
      const auto& p = oa.set[0].points[static_cast<std::size_t>(i)];
      int match = 0;
      for (int j = 0; j < ob.set[0].count; ++j) {
        const auto& q = ob.set[0].points[static_cast<std::size_t>(j)];
        if ((p.q_PF - q.q_PF).norm() < 1e-9 && (p.n_PF - q.n_PF).norm() < 1e-9 &&
            std::abs(p.penetration_m - q.penetration_m) < 1e-9) {
          ++match;
        }
      }
      EXPECT_EQ(match, 1) << k << " point " << i;
    }
  }
  // Washout: the platform moves back at 1.2 m/s in the lab, the avatar forward as much.
  Vem w(shipped("demo.yaml"));
  int fulls = 0;
  for (int k = 0; k < 100; ++k) {
    const double s = 1.2 * 0.005 * k;
    const Eigen::Isometry3d lab = pose(Vec3(0.3 - s, 0.15, 0.149));
    const Eigen::Isometry3d W = pose(Vec3(22.0 + s, 0.0, 0.0));
    const VemOutput& o = w.step(k * 5 * kMs, feet(lab, kAir), W);
    if (o.kind[0] == SampleKind::kFull) ++fulls;
    ASSERT_EQ(o.current[0].count, 4);
  }
  EXPECT_EQ(fulls, 5);  // the first and the 100 ms refreshes: the world pose never changed
}

TEST(Vem, BadInputsAreRejectedAndCounted) {
  Vem vem(shipped("floor.yaml"));
  const Eigen::Isometry3d good = pose(Vec3(0, 0.15, -0.001));
  Eigen::Isometry3d nan = good;
  nan.translation().x() = std::nan("");
  Eigen::Isometry3d inf_rot = good;
  inf_rot.linear()(0, 1) = INFINITY;
  Eigen::Isometry3d sheared = good;
  sheared.linear()(0, 1) = 0.3;
  Eigen::Isometry3d mirrored = good;
  mirrored.linear()(2, 2) = -1.0;

  const VemOutput& o = vem.step(0, feet(nan, good), kI);
  EXPECT_FALSE(o.send[0]);
  EXPECT_EQ(o.kind[0], SampleKind::kRejected);
  EXPECT_TRUE(o.send[1]);  // the other foot goes on
  std::int64_t t = 5 * kMs;
  for (const auto& bad : {inf_rot, sheared, mirrored}) {
    EXPECT_FALSE(vem.step(t, feet(bad, good), kI).send[0]);
    t += 5 * kMs;
  }
  EXPECT_EQ(vem.stats().rejected_input[0], 4U);
  Eigen::Isometry3d W = kI;
  W.translation().z() = std::nan("");
  const VemOutput& both = vem.step(t, feet(good, good), W);
  EXPECT_EQ(both.count(), 0);
  EXPECT_EQ(vem.stats().rejected_input[1], 1U);
  // Time going back is refused as well; the first good query after all that is a full sample.
  EXPECT_TRUE(vem.step(t, feet(good, good), kI).send[0]);
  EXPECT_FALSE(vem.step(t - kMs, feet(good, good), kI).send[0]);
  EXPECT_EQ(vem.stats().rejected_input[0], 6U);
}

// GIVEN a 300-byte budget THEN only the points that fit (the sizes by the real serializer).
TEST(Vem, ByteBudgetCapsThePoints) {
  cdli::haptics::WireStorage st;
  cdli_haptics_msg_ContactSet wire{};
  std::array<std::uint32_t, 9> size{};
  for (int n = 0; n <= 8; ++n) {
    ContactSet s;
    s.count = n;
    cdli::haptics::to_wire(s, st, wire);
    size[static_cast<std::size_t>(n)] = cdli::haptics::serialized_size(wire);
  }
  EXPECT_LE(size[8], 512U);
  Vem full(shipped("terrain.yaml"));
  EXPECT_EQ(full.max_points(), 8);
  VemConfig cfg;
  cfg.budget_bytes = 300;
  Vem small(shipped("terrain.yaml"), cfg);
  int fit = 0;
  while (fit < 8 && size[static_cast<std::size_t>(fit + 1)] <= 300U) ++fit;
  EXPECT_EQ(small.max_points(), fit);
  EXPECT_LT(fit, 8);
  const VemOutput& o = small.step(0, feet(pose(Vec3(0.3, 0.1, 0.0), rpy_rad(0, 0, 0.4)), kAir), kI);
  EXPECT_EQ(o.set[0].count, fit);
  EXPECT_LE(o.bytes[0], 300U);
  EXPECT_EQ(small.stats().points_capped[0], 1U);
}

// Every sample of a walk over the demo scene and the terrain passes the host's own validation
// (haptics::ContactInbox with the VEM's material table) and its measured size is the real one.
TEST(Vem, EverySampleIsAcceptedByTheHost) {
  for (const char* name : {"demo.yaml", "terrain.yaml", "mat.yaml"}) {
    const Scene scene = shipped(name);
    Vem vem(scene);
    cdli::haptics::ContactInbox inbox[2] = {cdli::haptics::ContactInbox(0), cdli::haptics::ContactInbox(1)};
    const World& w = vem.world();
    std::uint64_t sent = 0;
    const int n = cases() * 3;
    for (int k = 0; k < n; ++k) {
      std::array<Eigen::Isometry3d, 2> lab;
      for (int f = 0; f < 2; ++f) {
        // 1.6 m whatever the case count: over the first riser and into the second (the toe kicks it).
        const double x = (std::string(name) == "demo.yaml" ? 21.5 : 0.0) + 1.6 * k / n + 0.3 * f;
        const double y = f == 0 ? 0.15 : -0.15;
        GroundHit g;
        const double z = w.ground(x, y, g) ? g.z_m : 0.0;
        // A gait-like bob: in and out of contact, up to 8 mm deep, with a small pitch.
        const double phase = 60.0 * k / n + 3.0 * f;
        lab[static_cast<std::size_t>(f)] =
            pose(Vec3(x, y, z + 0.012 * std::sin(phase) + 0.004), rpy_rad(0.0, 0.08 * std::cos(phase), 0.0));
      }
      const VemOutput& o = vem.step(k * 5 * kMs, lab, kI);
      for (int f = 0; f < 2; ++f) {
        if (!o.send[static_cast<std::size_t>(f)]) continue;
        cdli::haptics::WireStorage st;
        cdli_haptics_msg_ContactSet wire{};
        cdli::haptics::to_wire(o.set[static_cast<std::size_t>(f)], st, wire);
        EXPECT_EQ(cdli::haptics::serialized_size(wire), o.bytes[static_cast<std::size_t>(f)]);
        EXPECT_LE(o.bytes[static_cast<std::size_t>(f)], 512U);
        const auto r = inbox[f].offer(wire, vem.materials());
        EXPECT_EQ(r, cdli::haptics::Reject::kNone) << name << " " << k << ": " << cdli::haptics::to_string(r);
        ++sent;
      }
    }
    EXPECT_EQ(inbox[0].accepted() + inbox[1].accepted(), sent);
    if (std::string(name) == "demo.yaml") {
      EXPECT_GT(vem.stats().depth_clamped[1], 0U);  // the toe kicked into a riser: clamped, still valid
    }
  }
}

TEST(Vem, StepAndGroundAllocateNothing) {
  Vem demo(shipped("demo.yaml"));
  Vem terrain(shipped("terrain.yaml"));
  const int n = cases();
  auto walk = [&](int k) {
    const double s = 0.002 * k;
    (void)demo.step(k * 5 * kMs, feet(pose(Vec3(22.0 + s, 0.15, 0.148)), pose(Vec3(22.4 + s, -0.15, 0.296))), kI);
    GroundHit hit;  // the walker's terrain query: also allocation-free
    (void)terrain.ground(-0.9 + 0.0137 * (k % 400), -1.4 + 0.0071 * (k % 400), hit);
    (void)demo.ground(0.19 * (k % 400), 0.15, hit);
    (void)terrain.step(k * 5 * kMs,
                       feet(pose(Vec3(0.2 + s, 0.1, 0.01), rpy_rad(0, 0.02, s)), pose(Vec3(0.5 + s, -0.1, 0.0))), kI);
  };
  walk(0);  // ODE's per-thread data exists after the constructor; the first query is counted too
  g_allocs = 0;
  g_counting = true;
  for (int k = 1; k < n; ++k) walk(k);
  g_counting = false;
  EXPECT_EQ(g_allocs.load(), 0);
  EXPECT_GT(terrain.stats().full[0], 0U);
}

// Two VEMs fed the same random walk give bit-identical samples.
TEST(Vem, Deterministic) {
  Vem a(shipped("terrain.yaml"));
  Vem b(shipped("terrain.yaml"));
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int compared = 0;
  for (int k = 0; k < cases(); ++k) {
    std::array<Eigen::Isometry3d, 2> lab;
    for (auto& x : lab)
      x = pose(Vec3(1.0 + u(rng), 0.8 * u(rng), 0.02 * u(rng)), rpy_rad(0.05 * u(rng), 0.05 * u(rng), u(rng)));
    const VemOutput& oa = a.step(k * 5 * kMs, lab, kI);
    const VemOutput& ob = b.step(k * 5 * kMs, lab, kI);
    for (std::size_t f = 0; f < 2; ++f) {
      ASSERT_EQ(oa.send[f], ob.send[f]);
      if (!oa.send[f]) continue;
      EXPECT_EQ(oa.set[f].seq, ob.set[f].seq);
      EXPECT_EQ(oa.set[f].stamp_ns, ob.set[f].stamp_ns);
      EXPECT_TRUE(same_points(oa.set[f], ob.set[f]));
      compared += oa.set[f].count;
    }
  }
  EXPECT_GT(compared, cases());
}

TEST(Vem, RateIsClampedToAtLeast100Hz) {
  VemConfig cfg;
  cfg.rate_hz = 50.0;
  EXPECT_EQ(Vem(shipped("floor.yaml"), cfg).period_ns(), 10 * kMs);
  cfg.rate_hz = 400.0;
  EXPECT_EQ(Vem(shipped("floor.yaml"), cfg).period_ns(), 2'500'000);
}

// GIVEN a still foot and a VEM that restarts (a new instance: seq from 1 again, later stamps)
// THEN the host's inbox adopts the new stream at its third sample (20 ms after the first), because
// stamps strictly increase even across heartbeats of held points.
TEST(Vem, RestartedVemIsAdoptedByTheHostWithAStillFoot) {
  const Scene scene = shipped("floor.yaml");
  cdli::haptics::ContactInbox inbox(0);
  const Eigen::Isometry3d X = pose(Vec3(0.2, 0.15, -0.001));
  auto offer = [&](const VemOutput& o, const Vem& v) {
    cdli::haptics::WireStorage st;
    cdli_haptics_msg_ContactSet wire{};
    cdli::haptics::to_wire(o.set[0], st, wire);
    return inbox.offer(wire, v.materials());
  };
  std::int64_t t = 0;
  {
    Vem first(scene);
    for (int k = 0; k < 400; ++k, t += 5 * kMs) {
      const VemOutput& o = first.step(t, feet(X, kAir), kI);
      if (o.send[0]) {
        ASSERT_EQ(offer(o, first), cdli::haptics::Reject::kNone);
      }
    }
  }
  t += 200 * kMs;  // the restart takes a while
  Vem second(scene);
  int samples = 0;
  int accepted_after = -1;
  for (int k = 0; k < 40 && accepted_after < 0; ++k, t += 5 * kMs) {
    const VemOutput& o = second.step(t, feet(X, kAir), kI);
    if (!o.send[0]) continue;
    ++samples;
    if (offer(o, second) == cdli::haptics::Reject::kNone) accepted_after = samples;
  }
  EXPECT_EQ(accepted_after, 3);
  EXPECT_EQ(inbox.restarts(), 1U);
}

// The whole path over DDS (loopback): the material table written once before the host's reader
// exists (transient-local: a late reader still gets it), then the VEM's samples; the host's
// subscriber validates every one with the table it received.
TEST(Vem, MaterialsAndSetsOverDdsLoopback) {
  const Scene scene = shipped("mat.yaml");
  Vem vem(scene);
  cdli::haptics::ContactDds pub;
  std::string err;
  ASSERT_TRUE(pub.open(DDS_DOMAIN_DEFAULT, true, false, err)) << err;
  MaterialWire mw;
  cdli_haptics_msg_MaterialTable table{};
  to_wire(vem.materials(), mw, table);
  ASSERT_TRUE(pub.write(table));
  cdli::haptics::ContactDds sub;
  ASSERT_TRUE(sub.open(DDS_DOMAIN_DEFAULT, false, true, err)) << err;
  ASSERT_TRUE(pub.wait_matched(0, 5000));
  ASSERT_TRUE(pub.wait_matched(1, 5000));
  cdli::haptics::ContactInbox left(0);
  cdli::haptics::ContactInbox right(1);
  int written = 0;
  for (int k = 0; k < 40; ++k) {
    const double z = 0.05 - 0.004 * std::sin(0.2 * k);  // in and out of the foam
    const VemOutput& o = vem.step(k * 5 * kMs, feet(pose(Vec3(0.5, 0.15, z)), pose(Vec3(0.5, -0.15, 0.045))), kI);
    for (std::size_t f = 0; f < 2; ++f) {
      if (!o.send[f]) continue;
      cdli::haptics::WireStorage st;
      cdli_haptics_msg_ContactSet w{};
      cdli::haptics::to_wire(o.set[f], st, w);
      ASSERT_TRUE(pub.write(w));
      ++written;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    (void)sub.poll(left, right);
  }
  for (int i = 0; i < 200 && left.accepted() + right.accepted() + left.rejected() + right.rejected() <
                                 static_cast<std::uint64_t>(written);
       ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    (void)sub.poll(left, right);
  }
  EXPECT_EQ(sub.materials().count, static_cast<int>(scene.materials.size()));
  ASSERT_NE(sub.materials().find(2), nullptr);
  EXPECT_EQ(sub.materials().find(2)->kind, cdli::haptics::MaterialKind::kSoft);
  EXPECT_EQ(left.rejected() + right.rejected(), 0U);
  // Best effort on loopback: (nearly) everything arrives; at least the last set of each foot.
  EXPECT_GE(left.accepted() + right.accepted(), static_cast<std::uint64_t>(written) * 9 / 10);
  EXPECT_EQ(left.last_good().material.id, 2);
  EXPECT_GT(right.last_good().count, 0);
}

// GIVEN the sole 4 mm above the floor (inside the 10 mm contact margin) THEN the set carries the
// sole's points with the gap as a negative penetration (-4 mm), which the host's validation
// accepts; 15 mm above, beyond the margin, the set is empty.
TEST(Vem, GivenTheSoleWithinTheContactMarginThenItsPointsCarryTheGapAsANegativePenetration) {
  VemConfig cfg;
  Vem vem(shipped("floor.yaml"), cfg);
  const VemOutput& o = vem.step(0, feet(pose(Vec3(0, 0.15, 0.004)), kAir), kI);
  ASSERT_GT(o.current[0].count, 0);
  for (int i = 0; i < o.current[0].count; ++i) {
    EXPECT_NEAR(o.current[0].points[static_cast<std::size_t>(i)].penetration_m, -0.004, 1e-9) << i;
    EXPECT_NEAR(o.current[0].points[static_cast<std::size_t>(i)].q_PF.z(), cfg.foot[0].lo_PF.z(), 1e-9) << i;
  }
  const VemOutput& far = vem.step(5 * kMs, feet(pose(Vec3(0, 0.15, 0.015)), kAir), kI);
  EXPECT_EQ(far.current[0].count, 0);
}

namespace {
// The left foot's set at one pose, on a fresh VEM of `scene`.
ContactSet set_at(const Scene& scene, const Eigen::Isometry3d& left) {
  Vem vem(scene);
  return vem.step(0, feet(left, kAir), kI).set[0];
}
}  // namespace

// GIVEN a sole across the seam of the floor and the demo scene's slope (both concrete), pitched
// 2 deg toe-up so that its heel is 1 mm into the floor and its toe 1 mm into the 4 deg slope
// WHEN the VEM selects THEN the set holds both ends: heel points with the floor's normal and toe
// points with the slope's (in G_PF), so the host sees the sole supported at both, not a line
// under one end flipping between the objects. GIVEN a rigid floor beside a soft mat of another
// kind THEN only the deepest object's points go (one set, one material, one rendering).
TEST(Vem, GivenASoleAcrossASeamOfOneKindThenItsPointsOnBothObjectsGoTogether) {
  const double th = 2.0 * M_PI / 180.0;
  const double slope = std::atan(0.28 / 4.0);  // the demo scene's slope: 0.28 m over 4 m
  const double zc = -0.001 + 0.13 * std::sin(th);
  const ContactSet s = set_at(shipped("demo.yaml"), pose(Vec3(6.0, 0.15, zc), rpy_rad(0.0, -th, 0.0)));
  int heel = 0, toe = 0;
  for (int i = 0; i < s.count; ++i) {
    const auto& p = s.points[static_cast<std::size_t>(i)];
    // The floor's normal seen from the sole pitched -th, and the slope's (pitched -slope).
    const Vec3 n_floor = rpy_rad(0.0, -th, 0.0).transpose() * Vec3::UnitZ();
    const Vec3 n_slope = rpy_rad(0.0, -th, 0.0).transpose() * rpy_rad(0.0, -slope, 0.0) * Vec3::UnitZ();
    if (p.q_PF.x() < -0.1) {
      ++heel;
      EXPECT_LT((p.n_PF - n_floor).norm(), 1e-6) << i;
    }
    if (p.q_PF.x() > 0.1) {
      ++toe;
      EXPECT_LT((p.n_PF - n_slope).norm(), 1e-6) << i;
    }
  }
  EXPECT_GE(heel, 2);
  EXPECT_GE(toe, 2);
  // Rigid floor, soft box flush with it from x = 0 on: the sole across x = 0 gets one object.
  const Scene mixed = from_text(R"(
materials:
  - {name: concrete, id: 1, kind: rigid, stiffness_N_m: 1.0e5, damping_N_s_m: 500, mu_s: 0.8, mu_c: 0.6, restitution: 0.2}
  - {name: foam, id: 2, kind: soft, stiffness_N_m: 5000, damping_N_s_m: 60, mu_s: 0.9, mu_c: 0.7, restitution: 0.1}
objects:
  - {name: floor, kind: floor, material: concrete, height_m: 0.0}
  - {name: mat, kind: mat, material: foam, centre_m: [0.5, 0.0, -0.05], size_m: [1.0, 1.0, 0.1]}
)");
  const ContactSet m = set_at(mixed, pose(Vec3(0.0, 0.0, -0.001)));
  // The floor (the lower id at equal depth) alone: its four sole corners, none of the mat's
  // points along its edge at x = 0.
  EXPECT_EQ(m.material.id, 1U);
  EXPECT_EQ(m.count, 4);
  for (int i = 0; i < m.count; ++i)
    EXPECT_NEAR(std::abs(m.points[static_cast<std::size_t>(i)].q_PF.x()), 0.13, 1e-9) << i;
}

// ODE's box-box test reports an edge-edge contact as one point: a sole tilted between the two
// faces of the slope's top edge and rolled by 3 mrad touches the edge across its width, but ODE
// names one corner (both boxes the same one). The host then renders a point contact with every
// rotation free, and the SIL walk's plate spun on it. The VEM probes the sole against such a box.
// GIVEN a foot lifting past a stair's nosing, its toe 1 mm into the riser of the demo's third
// stair (x = 23.2 m, top 0.45 m) and its sole 2 cm below that tread (recorded in the SIL walk,
// seed 1, 45.082 s) THEN its contacts are the riser's (normal against the toe), none the tread's
// 2 cm deep: the sole is beside the step, not on it.
TEST(Vem, GivenAToeAgainstARiserBelowTheTreadThenItsContactsAreTheRisersNotTheTreadsTop) {
  // Yawed 0.03 rad as recorded, so one toe corner leads: box-box reports that corner alone and
  // the sole probe runs.
  for (const double yaw : {0.03, -0.03}) {
    const double lead_m = 0.13 * std::cos(yaw) + 0.05 * std::abs(std::sin(yaw));
    const ContactSet s =
        set_at(shipped("demo.yaml"), pose(Vec3(23.2 + 0.001 - lead_m, 0.15, 0.45 - 0.02), rpy_rad(0.002, 0.005, yaw)));
    ASSERT_GE(s.count, 1) << "yaw " << yaw;
    for (int i = 0; i < s.count; ++i) {
      const auto& p = s.points[static_cast<std::size_t>(i)];
      EXPECT_LT(p.n_PF.z(), 0.5) << "yaw " << yaw << " point " << i << " depth " << p.penetration_m;
      EXPECT_LT(p.n_PF.x(), -0.9) << "yaw " << yaw << " point " << i;
    }
  }
}

// GIVEN a sole on the demo's slope-down just past the plateau, its heel a few mm behind the
// plateau's end and below its level (the pose the SIL walk recorded: the stance foot was pushed
// along the slope with 200-400 N by that face) WHEN the VEM collides THEN no point carries the
// plateau's end-face normal: the slope covers that face, so it is a seam, not a surface. ODE
// tests each object alone and reported it (probed: n = +x at 2.4-5 mm for these poses).
TEST(Vem, GivenAHeelUnderThePlateausLevelWhereTheSlopeBeginsThenItsHiddenEndFaceIsNoContact) {
  const double slope = std::atan(0.28 / 4.0);
  const Scene scene = shipped("demo.yaml");
  for (const double low : {0.005, 0.01}) {
    for (const double back : {0.0035, 0.006}) {
      Eigen::Isometry3d T = pose(Vec3::Zero(), rpy_rad(0.0, slope + 0.005, 0.0));
      T.translation() = Vec3(13.0 - back, 0.15, 0.28 - low) - T.linear() * Vec3(-0.13, 0.0, 0.0);
      const ContactSet s = set_at(scene, T);
      EXPECT_GE(s.count, 3) << "low " << low << " back " << back;
      for (int i = 0; i < s.count; ++i) {
        const auto& p = s.points[static_cast<std::size_t>(i)];
        EXPECT_GT(p.n_PF.z(), 0.99) << "low " << low << " back " << back << " point " << i;
      }
    }
  }
}

TEST(Vem, GivenASoleTiltedAcrossTheSlopesTopEdgeAndRolledThenItsSetSpansTheSoleNotOneCorner) {
  const double slope = std::atan(0.28 / 4.0);
  for (const double roll : {0.003, 0.01, 0.02}) {
    for (const double share : {0.25, 0.5, 0.75}) {
      const ContactSet s = set_at(shipped("demo.yaml"),
                                  pose(Vec3(10.0 - 0.011, 0.15, 0.28 - 0.0005), rpy_rad(roll, -share * slope, 0.0)));
      bool left = false, right = false;
      for (int i = 0; i < s.count; ++i) {
        const auto& p = s.points[static_cast<std::size_t>(i)];
        if (std::abs(p.q_PF.x() - 0.011) > 0.07) continue;  // near the edge
        left = left || p.q_PF.y() > 0.04;
        right = right || p.q_PF.y() < -0.04;
        EXPECT_GT(p.n_PF.z(), 0.99) << "roll " << roll << " share " << share;  // a face's normal, not a wall's
      }
      EXPECT_GE(s.count, 3) << "roll " << roll << " share " << share;
      EXPECT_TRUE(left && right) << "roll " << roll << " share " << share;
    }
  }
}

// The poses the live VEM queries with (cdli-vem, from the bridge's PlatformState): GIVEN a
// platform tracked in ACTIVE WHEN the machine goes SAFE_STOP (the other platform's stop) THEN
// the VEM keeps using the bridge's pose of this one, which still carries the walker (before:
// the home pose, so a foot on a stair tread lost its floor and fell); before the first ACTIVE and
// after a reset it is the fixture's home pose; a non-rotation is refused and the last pose kept.
TEST(PoseSource, TrackedPlatformKeepsTheBridgesPoseThroughSafeStopAndEStopHomeBeforeActive) {
  std::array<Eigen::Isometry3d, 2> home{Eigen::Isometry3d::Identity(), Eigen::Isometry3d::Identity()};
  home[0].translation() = Vec3(0.0, 0.1, 0.6);
  home[1].translation() = Vec3(0.0, -0.1, 0.6);
  PoseSource ps(home);
  const Eigen::Quaterniond tilt(Eigen::AngleAxisd(0.1, Vec3::UnitY()));
  const Vec3 on_stair(0.3, -0.17, 0.85);
  constexpr std::uint8_t kBoot = 0, kReady = 2, kArmed = 3, kActive = 4, kSafeStop = 5, kEStop = 6;
  for (const std::uint8_t s : {kBoot, kReady, kArmed}) {
    ASSERT_TRUE(ps.update(1, s, on_stair, tilt));
    EXPECT_FALSE(ps.tracked(1));
    EXPECT_TRUE(ps.lab_from_PF()[1].isApprox(home[1])) << "state " << int(s);
  }
  ASSERT_TRUE(ps.update(1, kActive, on_stair, tilt));
  EXPECT_TRUE(ps.tracked(1));
  EXPECT_TRUE(ps.lab_from_PF()[1].translation().isApprox(on_stair));
  EXPECT_TRUE(ps.lab_from_PF()[1].linear().isApprox(tilt.toRotationMatrix()));
  const Vec3 lower(0.31, -0.17, 0.84);
  for (const std::uint8_t s : {kSafeStop, kEStop}) {
    ASSERT_TRUE(ps.update(1, s, lower, tilt));
    EXPECT_TRUE(ps.tracked(1));
    EXPECT_TRUE(ps.lab_from_PF()[1].translation().isApprox(lower)) << "state " << int(s);
  }
  // The other platform, never ACTIVE, stays at its home pose meanwhile.
  ASSERT_TRUE(ps.update(0, kSafeStop, on_stair, tilt));
  EXPECT_FALSE(ps.tracked(0));
  EXPECT_TRUE(ps.lab_from_PF()[0].isApprox(home[0]));
  // A broken sample is refused and the last pose kept; a bad index too.
  EXPECT_FALSE(ps.update(1, kSafeStop, Vec3(NAN, 0.0, 0.8), tilt));
  EXPECT_FALSE(ps.update(1, kSafeStop, lower, Eigen::Quaterniond(0.0, 0.0, 0.0, 0.0)));
  EXPECT_FALSE(ps.update(2, kActive, lower, tilt));
  EXPECT_TRUE(ps.lab_from_PF()[1].translation().isApprox(lower));
  // A reset and a new sequence: the fixture again until ACTIVE.
  ASSERT_TRUE(ps.update(1, kReady, lower, tilt));
  EXPECT_FALSE(ps.tracked(1));
  EXPECT_TRUE(ps.lab_from_PF()[1].isApprox(home[1]));
}
