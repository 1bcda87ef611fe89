// SPDX-License-Identifier: Apache-2.0
#pragma once
// The contact set one foot receives from the VEM, its material, the validation of a received
// set, and the lock-free hand-over from the DDS thread to the 1 kHz cycle.
#include <array>
#include <atomic>
#include <cstdint>

#include "cdli/haptics/types.hpp"

extern "C" {
struct cdli_haptics_msg_ContactSet;
struct cdli_haptics_msg_MaterialTable;
}

namespace cdli::haptics {

enum class MaterialKind : std::uint8_t { kRigid = 0, kSoft = 1 };

struct Material {
  std::uint16_t id{0};
  MaterialKind kind{MaterialKind::kRigid};
  double stiffness_N_m{1.0e5};  // per contact point
  double damping_N_s_m{500.0};
  double inertia_kg{0.0};
  double mu_s{0.8};
  double mu_c{0.6};
  double restitution{0.2};
};

struct ContactPoint {
  Vec3 q_PF{Vec3::Zero()};    // contact point, m
  Vec3 n_PF{Vec3::UnitZ()};   // the object's outward unit normal (toward the foot)
  Vec3 t_PF{Vec3::UnitX()};   // unit tangent, normal to n_PF
  double penetration_m{0.0};  // depth into the object along -n_PF
};

struct ContactSet {
  std::uint32_t seq{0};
  std::int64_t stamp_ns{0};
  std::uint8_t foot{0};
  std::uint32_t object_id{0};
  Material material{};
  int count{0};
  std::array<ContactPoint, kMaxContacts> points{};
};

inline constexpr int kMaxMaterials = 32;

struct MaterialTable {
  std::uint32_t version{0};
  int count{0};
  std::array<Material, kMaxMaterials> materials{};
  [[nodiscard]] const Material* find(std::uint16_t id) const;
  // Adds or replaces; false when the table is full or the material is not physical.
  bool put(const Material& m);
};

// Why a received set was rejected; the counters are indexed by it.
enum class Reject : std::uint8_t {
  kNone = 0,
  kNonFinite,        // NaN or Inf anywhere
  kTooMany,          // more than kMaxContacts points
  kSizeMismatch,     // points, normals, tangents and penetrations of different lengths
  kBadNormal,        // |n| not 1 within 1e-3
  kBadTangent,       // |t| not 1, or t not normal to n, within 1e-3
  kBadPenetration,   // negative or beyond the limit
  kOutOfRange,       // a point farther than the limit from the F/T origin
  kUnknownMaterial,  // material id not in the table, or the table not yet received
  kWrongFoot,
  kStale,           // seq not newer than the last accepted one
  kRestartPending,  // a restarted VEM's set (seq behind, stamp ahead), held until the restart is confirmed
  kCount
};
const char* to_string(Reject r);

struct ValidationLimits {
  double unit_tol{1e-3};  // float32 normals are unit within this
  double max_penetration_m{0.10};
  // A VEM may send points a little before they touch (its contact margin): a negative
  // penetration is the gap to the surface, down to this.
  double max_gap_m{0.05};
  double max_point_distance_m{0.5};
  // A VEM that restarts counts seq from 0 again. Its sets are behind in seq but ahead in time
  // (stamp_ns is on the host's monotonic clock, which a process restart does not reset): after
  // this many such sets in a row, each newer than the one before in seq and stamp, with no set of
  // the old stream accepted in between, the new stream is adopted (and counted).
  int restart_confirm_sets{3};
};

// Checks a wire set and converts it. Pure: no state, no allocation.
Reject validate(const cdli_haptics_msg_ContactSet& wire, const MaterialTable& materials, std::uint8_t foot,
                const ValidationLimits& limits, ContactSet& out);
// Converts a wire table; kNonFinite/kTooMany/kBadPenetration-style problems reject it whole.
Reject convert(const cdli_haptics_msg_MaterialTable& wire, MaterialTable& out);

// Single-producer single-consumer latest-value hand-over (triple buffer). The writer never
// waits for the reader and the reader never waits for the writer; no locks.
template <typename T>
class LatestValue {
 public:
  // Writer side (the DDS thread).
  void publish(const T& v) {
    buf_[back_] = v;
    const unsigned prev = mid_.exchange(back_ | kFresh, std::memory_order_acq_rel);
    back_ = prev & kIndex;
  }
  // Reader side (the 1 kHz cycle): true and the newest value when one arrived since last time.
  bool take(T& out) {
    if ((mid_.load(std::memory_order_relaxed) & kFresh) == 0U) return false;
    const unsigned prev = mid_.exchange(front_, std::memory_order_acq_rel);
    front_ = prev & kIndex;
    out = buf_[front_];
    return true;
  }

 private:
  static constexpr unsigned kFresh = 4U;
  static constexpr unsigned kIndex = 3U;
  std::array<T, 3> buf_{};
  unsigned back_{0};
  unsigned front_{1};
  std::atomic<unsigned> mid_{2};
};

// The receiving end for one foot: validates each wire set, counts rejections by reason, and
// hands the good ones to the cycle. Rejected sets leave the last good one in place.
class ContactInbox {
 public:
  explicit ContactInbox(std::uint8_t foot, ValidationLimits limits = {}) : foot_(foot), limits_(limits) {}
  // DDS thread.
  Reject offer(const cdli_haptics_msg_ContactSet& wire, const MaterialTable& materials);
  // 1 kHz cycle: true when a new good set arrived since the last call.
  bool take(ContactSet& out) { return slot_.take(out); }
  [[nodiscard]] std::uint64_t accepted() const { return accepted_.load(std::memory_order_relaxed); }
  [[nodiscard]] std::uint64_t rejected() const { return rejected_total_.load(std::memory_order_relaxed); }
  [[nodiscard]] std::uint64_t rejected(Reject r) const {
    return rejected_[static_cast<std::size_t>(r)].load(std::memory_order_relaxed);
  }
  [[nodiscard]] const ContactSet& last_good() const { return last_good_; }  // DDS thread only
  [[nodiscard]] std::uint64_t restarts() const { return restarts_.load(std::memory_order_relaxed); }

 private:
  std::uint8_t foot_;
  ValidationLimits limits_;
  bool have_seq_{false};
  ContactSet last_good_{};
  int restart_run_{0};  // consecutive sets of a candidate restarted stream
  std::uint32_t restart_seq_{0};
  std::int64_t restart_stamp_ns_{0};
  std::atomic<std::uint64_t> restarts_{0};
  LatestValue<ContactSet> slot_{};
  std::atomic<std::uint64_t> accepted_{0};
  std::atomic<std::uint64_t> rejected_total_{0};
  std::array<std::atomic<std::uint64_t>, static_cast<std::size_t>(Reject::kCount)> rejected_{};
};

}  // namespace cdli::haptics
