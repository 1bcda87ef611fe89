// SPDX-License-Identifier: Apache-2.0
#pragma once
// The VEM stand-in: a scene, both feet, and the contact sets the host's haptics receive.
//
//   Vem vem(scene, VemConfig{});               // once; allocates here only
//   send(vem.materials());                     // once, reliable + transient-local
//   every period_ns():                          // >= 100 Hz, 200 Hz by default
//     const VemOutput& o = vem.step(now_ns, lab_from_PF, world_from_lab);
//     for (int f = 0; f < 2; ++f) if (o.send[f]) publish(o.set[f]);
//
// Frames: lab_from_PF[f] is platform f's pose in the lab/machine frame G_g (F/T origin, Q);
// world_from_lab is the avatar transform (haptics::Washout::world_from_lab()); the foot box sits
// at world_from_lab * lab_from_PF in the scene. Sets are in G_PF.
//
// What goes out (docs/vem.md, "Deadband"): per foot, a *full* sample when the selected points
// changed beyond the deadband since the last full one (new object, new count, or a point moved,
// turned or sank more than its threshold), or when the last full one is max_hold_ns old; else a
// *heartbeat* at least every heartbeat_ns: the last full sample again (same points; the stamp is
// that of the collision query the points come from, plus 1 ns per repeat, so the host's proxy
// anchors them at the platform pose they were computed for and stamps still strictly increase),
// a new seq. Between those, nothing. An empty
// set (count 0) says "touching nothing". haptics::FootHaptics replaces its set by every sample it
// receives, so a sample always carries the whole point set.
//
// step() allocates nothing, takes no lock and never blocks; a bad input (non-finite or
// non-rigid pose, time going back) skips that foot's sample and is counted.
#include <array>
#include <cstdint>

#include "ContactSet.h"
#include "cdli/haptics/contact_set.hpp"
#include "cdli/vem/collision.hpp"
#include "cdli/vem/scene.hpp"

namespace cdli::vem {

struct Deadband {
  double position_m{0.002};
  double normal_rad{0.02};
  double penetration_m{0.0005};
};

struct VemConfig {
  double rate_hz{200.0};                  // collision queries per second (>= 100)
  std::int64_t heartbeat_ns{10'000'000};  // a sample per foot at least this often
  std::int64_t max_hold_ns{100'000'000};  // a held set is recomputed this often (< host pose history 128 ms)
  Deadband deadband{};
  std::array<FootBox, 2> foot{};  // 0 left, 1 right
  SelectConfig select{};
  std::uint32_t budget_bytes{512};  // serialized ContactSet (XCDR2 + header)
  double max_penetration_m{0.099};
  // Points are sent this long before the sole touches (negative penetration: the gap). The host
  // then sees the surface coming: a foot pushing toward it is put in admittance in the gap and the
  // plate is brought onto the surface under position control, instead of meeting it at the
  // null-force law's speed one VEM period plus the latency late (docs/vem.md).
  double contact_margin_m{0.01};  // deeper is clamped: the host refuses beyond 0.10 m (float32 on the wire)
  int ode_contacts{64};           // per dCollide call: 32 saturates on ~4 % of terrain poses, losing patch area
};

enum class SampleKind : std::uint8_t { kNone = 0, kFull, kHeartbeat, kRejected };
const char* to_string(SampleKind k);

struct VemOutput {
  std::array<bool, 2> send{};                // per foot: publish set[f] now
  std::array<haptics::ContactSet, 2> set{};  // valid where send[f]
  std::array<SampleKind, 2> kind{};
  std::array<std::uint32_t, 2> bytes{};          // serialized size of set[f]
  std::array<haptics::ContactSet, 2> current{};  // this query's selection (diagnostics; not sent as such)
  std::array<int, 2> raw_contacts{};             // ODE contacts of this query, all objects
  [[nodiscard]] int count() const { return (send[0] ? 1 : 0) + (send[1] ? 1 : 0); }
};

struct VemStats {
  std::array<std::uint64_t, 2> full{};
  std::array<std::uint64_t, 2> heartbeats{};
  std::array<std::uint64_t, 2> quiet{};           // queries that sent nothing (deadband, heartbeat not due)
  std::array<std::uint64_t, 2> rejected_input{};  // bad pose or time: no query, no sample
  std::array<std::uint64_t, 2> raw_dropped{};     // ODE contacts beyond kMaxRawContacts
  std::array<std::uint64_t, 2> points_capped{};   // queries with more distinct points than the cap
  std::array<std::uint64_t, 2> depth_clamped{};   // queries with a point deeper than max_penetration_m
};

// The material table as its DDS sample (for ContactDds::write); `out` points into `storage`.
struct MaterialWire {
  std::array<cdli_haptics_msg_Material, haptics::kMaxMaterials> m{};
};
void to_wire(const haptics::MaterialTable& in, MaterialWire& storage, cdli_haptics_msg_MaterialTable& out);

class Vem {
 public:
  Vem(const Scene& scene, const VemConfig& cfg = {});
  // One query at now_ns (the caller's monotonic clock, the same as the host's: it becomes the
  // sets' stamp_ns). Call it every period_ns(); calling more often only sends more often.
  const VemOutput& step(std::int64_t now_ns, const std::array<Eigen::Isometry3d, 2>& lab_from_PF,
                        const Eigen::Isometry3d& world_from_lab);
  [[nodiscard]] const haptics::MaterialTable& materials() const { return materials_; }
  [[nodiscard]] std::int64_t period_ns() const { return period_ns_; }
  // Points per set the byte budget allows (<= kMaxContacts), and the serialized size by count.
  [[nodiscard]] int max_points() const { return max_points_; }
  [[nodiscard]] std::uint32_t sample_bytes(int count) const;
  [[nodiscard]] const VemStats& stats() const { return stats_; }
  [[nodiscard]] const World& world() const { return world_; }
  [[nodiscard]] const VemConfig& config() const { return cfg_; }
  // The highest surface under a world point (for a walker placing its feet); not real-time bound.
  bool ground(double x_G, double y_G, GroundHit& out) const { return world_.ground(x_G, y_G, out); }

 private:
  // A sole across the seam of two objects of one kind (the floor and the foot of a slope, the
  // floor and a stair's first tread) rests on both: the points of every object whose material
  // is of the deepest one's kind go out with its points, under its id and material (a set has
  // one). Otherwise the set flips between the objects, each one a line under the heel or the
  // toe, and the host renders the rotation about that line free while the sole is supported.
  void merge_seam(std::uint32_t deepest);
  struct FootState {
    bool have_sent{false};
    std::int64_t last_sample_ns{0};
    std::int64_t full_ns{0};  // query time of the last full sample
    std::int64_t last_query_ns{0};
    bool have_query{false};
    std::uint32_t seq{0};
    std::uint16_t idle_material{0};
    haptics::ContactSet sent{};  // the last full sample
  };
  bool changed(const haptics::ContactSet& now, const haptics::ContactSet& sent) const;

  VemConfig cfg_;
  World world_;
  haptics::MaterialTable materials_{};
  std::int64_t period_ns_{5'000'000};
  int max_points_{haptics::kMaxContacts};
  std::array<std::uint32_t, haptics::kMaxContacts + 1> bytes_{};
  std::array<FootState, 2> feet_{};
  RawContacts raw_{};
  VemOutput out_{};
  VemStats stats_{};
};

}  // namespace cdli::vem
