// SPDX-License-Identifier: Apache-2.0
#pragma once
// The live system's DDS side (Cyclone DDS 0.10, C API): one table of topics with their QoS,
// and a Node that owns a participant on the machine's domain and partition, creates writers and
// readers with exactly the QoS of the table (so every writer offers what every reader asks and
// they always match), and reports liveliness and matching. Not for the 1 kHz thread: dds_write
// allocates; the bridge's DDS thread calls this, fed through rt::SpscQueue.
#include <dds/dds.h>

#include <array>
#include <cstdint>
#include <string>

#include "Machine.h"

namespace cdli::dds {

enum class Topic : std::uint8_t {
  kPlatformState = 0,
  kReelStates,
  kSafetyEvent,
  kCommand,
  kCommandReply,
  kBridgeStats,
  kGeometry,
  kCount
};
inline constexpr std::size_t kTopics = static_cast<std::size_t>(Topic::kCount);

struct TopicQos {
  const char* name;
  const dds_topic_descriptor_t* type;
  bool reliable;
  bool transient_local;
  std::int32_t depth;        // KEEP_LAST depth
  std::int64_t deadline_ms;  // 0: none
  std::int64_t lease_ms;     // automatic liveliness lease; 0: infinite
};
// The one table; docs/dds.md reproduces it.
[[nodiscard]] const TopicQos& qos_of(Topic t) noexcept;

// Command operations. Arming ones (kArm, kActivate, kClearFaults, kSetMode, kParamSet,
// kParamSave) need a valid HMAC; kEStop, kDisable, kParamGet, kStatus need none.
enum class CommandOp : std::uint8_t {
  kEStop = 0,
  kDisable = 1,
  kArm = 2,
  kActivate = 3,
  kClearFaults = 4,
  kSetMode = 5,
  kParamGet = 6,
  kParamSet = 7,
  kParamSave = 8,
  kReset = 9,
};
[[nodiscard]] bool needs_authority(CommandOp op) noexcept;

struct NodeOptions {
  dds_domainid_t domain{DDS_DOMAIN_DEFAULT};
  // Several CDLIs on one network: each machine its own partition "cdli/<machine>" (and, if
  // they must not even discover each other, its own domain).
  std::string machine{"default"};
};

class Node {
 public:
  Node() = default;
  Node(const Node&) = delete;
  Node& operator=(const Node&) = delete;
  ~Node();
  // Creates the participant, the publisher/subscriber in the machine's partition and every
  // topic. Empty string on success, else what failed and Cyclone's reason.
  [[nodiscard]] std::string open(const NodeOptions& opt);
  // Lazily created, cached; 0 (and error() set) on failure.
  dds_entity_t writer(Topic t);
  dds_entity_t reader(Topic t);
  [[nodiscard]] bool write(Topic t, const void* sample);
  // Takes up to `max` samples into the caller's array of typed samples; returns the count of
  // valid ones (invalid-data samples, i.e. instance state changes, are skipped).
  int take(Topic t, void* samples, std::size_t sample_size, int max);
  // Readers: writers currently alive (liveliness) and matched; writers: matched readers.
  [[nodiscard]] int alive_writers(Topic t);
  [[nodiscard]] int matched(Topic t);
  [[nodiscard]] const std::string& error() const { return error_; }
  [[nodiscard]] const std::string& partition() const { return partition_; }

 private:
  dds_entity_t participant_{0};
  dds_entity_t publisher_{0};
  dds_entity_t subscriber_{0};
  std::array<dds_entity_t, kTopics> topic_{};
  std::array<dds_entity_t, kTopics> writer_{};
  std::array<dds_entity_t, kTopics> reader_{};
  std::string partition_;
  std::string error_;
};

// Serialized size of a sample (CDR v2 plus the 4-byte encapsulation header), for the budgets.
[[nodiscard]] std::uint32_t serialized_size(Topic t, const void* sample);

}  // namespace cdli::dds
