// SPDX-License-Identifier: Apache-2.0
#include "cdli/dds/node.hpp"

#include "cdli/dds/partition.hpp"

#include <dds/ddsi/ddsi_cdrstream.h>

#include <cstring>

namespace cdli::dds {

namespace {

// The QoS of every topic. State streams are best effort, keep-last-1 (a late sample is worse
// than none), with a deadline and a short automatic-liveliness lease so that a dead bridge shows
// within ~50 ms (issue: deadline-missed keeps firing after a publisher dies and the instance
// never goes NOT_ALIVE, so liveliness, not the deadline, detects a lost publisher). Events,
// commands and the geometry are reliable; events and the geometry transient-local so that a
// dashboard started late sees the log and the machine. Command replies are transient-local too:
// discovery is not symmetric, so a new cdli-ctl's reader can see the bridge's reply writer before
// that writer has matched the reader, and a reply written in that gap (an immediate refusal such
// as an unknown parameter) was lost to a volatile writer; the reader picks its own by nonce.
const std::array<TopicQos, kTopics> kTable{{
    {"cdli/PlatformState", &cdli_msg_PlatformState_desc, false, false, 1, 100, 50},
    {"cdli/ReelStates", &cdli_msg_ReelStates_desc, false, false, 1, 200, 50},
    {"cdli/SafetyEvent", &cdli_msg_SafetyEvent_desc, true, true, 64, 0, 0},
    {"cdli/Command", &cdli_msg_Command_desc, true, false, 16, 0, 0},
    {"cdli/CommandReply", &cdli_msg_CommandReply_desc, true, true, 16, 0, 0},
    {"cdli/BridgeStats", &cdli_msg_BridgeStats_desc, false, false, 1, 500, 50},
    {"cdli/Geometry", &cdli_msg_Geometry_desc, true, true, 1, 0, 0},
}};

dds_qos_t* make_qos(const TopicQos& q) {
  dds_qos_t* qos = dds_create_qos();
  if (q.reliable) {
    dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  } else {
    dds_qset_reliability(qos, DDS_RELIABILITY_BEST_EFFORT, 0);
  }
  dds_qset_durability(qos, q.transient_local ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, q.depth);
  dds_qset_deadline(qos, q.deadline_ms > 0 ? DDS_MSECS(q.deadline_ms) : DDS_INFINITY);
  dds_qset_liveliness(qos, DDS_LIVELINESS_AUTOMATIC, q.lease_ms > 0 ? DDS_MSECS(q.lease_ms) : DDS_INFINITY);
  return qos;
}

}  // namespace

const TopicQos& qos_of(Topic t) noexcept {
  return kTable[static_cast<std::size_t>(t)];
}

bool needs_authority(CommandOp op) noexcept {
  switch (op) {
    case CommandOp::kEStop:
    case CommandOp::kDisable:
    case CommandOp::kParamGet:
      return false;
    case CommandOp::kArm:
    case CommandOp::kActivate:
    case CommandOp::kClearFaults:
    case CommandOp::kSetMode:
    case CommandOp::kParamSet:
    case CommandOp::kParamSave:
    case CommandOp::kReset:
      return true;
  }
  return true;  // an unknown op is treated as the most dangerous kind
}

Node::~Node() {
  if (participant_ > 0) (void)dds_delete(participant_);
}

std::string Node::open(const NodeOptions& opt) {
  participant_ = dds_create_participant(opt.domain, nullptr, nullptr);
  if (participant_ < 0) {
    return std::string("dds_create_participant: ") + dds_strretcode(participant_) +
           " (is CYCLONEDDS_URI a readable config? the repo's is scripts/cyclonedds-loopback.xml)";
  }
  partition_ = machine_partition(opt.machine);
  if (std::string e = create_partitioned(participant_, partition_, publisher_, subscriber_); !e.empty()) return e;
  for (std::size_t i = 0; i < kTopics; ++i) {
    dds_qos_t* q = make_qos(kTable[i]);
    topic_[i] = dds_create_topic(participant_, kTable[i].type, kTable[i].name, q, nullptr);
    dds_delete_qos(q);
    if (topic_[i] < 0) return std::string("dds_create_topic ") + kTable[i].name + ": " + dds_strretcode(topic_[i]);
  }
  return {};
}

dds_entity_t Node::writer(Topic t) {
  const auto i = static_cast<std::size_t>(t);
  if (writer_[i] > 0) return writer_[i];
  dds_qos_t* q = make_qos(kTable[i]);
  const dds_entity_t w = dds_create_writer(publisher_, topic_[i], q, nullptr);
  dds_delete_qos(q);
  if (w < 0) {
    error_ = std::string("dds_create_writer ") + kTable[i].name + ": " + dds_strretcode(w);
    return 0;
  }
  writer_[i] = w;
  return w;
}

dds_entity_t Node::reader(Topic t) {
  const auto i = static_cast<std::size_t>(t);
  if (reader_[i] > 0) return reader_[i];
  dds_qos_t* q = make_qos(kTable[i]);
  const dds_entity_t r = dds_create_reader(subscriber_, topic_[i], q, nullptr);
  dds_delete_qos(q);
  if (r < 0) {
    error_ = std::string("dds_create_reader ") + kTable[i].name + ": " + dds_strretcode(r);
    return 0;
  }
  reader_[i] = r;
  return r;
}

bool Node::write(Topic t, const void* sample) {
  const dds_entity_t w = writer(t);
  if (w <= 0) return false;
  const dds_return_t rc = dds_write(w, sample);
  if (rc != DDS_RETCODE_OK) {
    error_ = std::string("dds_write ") + kTable[static_cast<std::size_t>(t)].name + ": " + dds_strretcode(rc);
    return false;
  }
  return true;
}

int Node::take(Topic t, void* samples, std::size_t sample_size, int max) {
  const dds_entity_t r = reader(t);
  if (r <= 0 || max <= 0) return 0;
  constexpr int kMax = 64;
  if (max > kMax) max = kMax;
  std::array<void*, kMax> ptrs{};
  std::array<dds_sample_info_t, kMax> info{};
  auto* base = static_cast<unsigned char*>(samples);
  for (int i = 0; i < max; ++i) ptrs[static_cast<std::size_t>(i)] = base + static_cast<std::size_t>(i) * sample_size;
  const dds_return_t n =
      dds_take(r, ptrs.data(), info.data(), static_cast<std::size_t>(max), static_cast<std::uint32_t>(max));
  if (n < 0) {
    error_ = std::string("dds_take: ") + dds_strretcode(n);
    return 0;
  }
  // Compact: keep the valid samples at the front, in order.
  int valid = 0;
  for (int i = 0; i < n; ++i) {
    if (!info[static_cast<std::size_t>(i)].valid_data) continue;
    if (valid != i) {
      std::memcpy(base + static_cast<std::size_t>(valid) * sample_size,
                  base + static_cast<std::size_t>(i) * sample_size, sample_size);
    }
    ++valid;
  }
  return valid;
}

int Node::alive_writers(Topic t) {
  const dds_entity_t r = reader(t);
  if (r <= 0) return 0;
  dds_liveliness_changed_status_t st{};
  if (dds_get_liveliness_changed_status(r, &st) != DDS_RETCODE_OK) return 0;
  return static_cast<int>(st.alive_count);
}

int Node::matched(Topic t) {
  const auto i = static_cast<std::size_t>(t);
  if (writer_[i] > 0) {
    dds_publication_matched_status_t st{};
    if (dds_get_publication_matched_status(writer_[i], &st) == DDS_RETCODE_OK)
      return static_cast<int>(st.current_count);
  } else if (reader_[i] > 0) {
    dds_subscription_matched_status_t st{};
    if (dds_get_subscription_matched_status(reader_[i], &st) == DDS_RETCODE_OK)
      return static_cast<int>(st.current_count);
  }
  return 0;
}

std::uint32_t serialized_size(Topic t, const void* sample) {
  dds_ostream_t os;
  dds_ostream_init(&os, 0, CDR_ENC_VERSION_2);
  (void)dds_stream_write(&os, static_cast<const char*>(sample), qos_of(t).type->m_ops);
  const std::uint32_t n = os.m_index;
  dds_ostream_fini(&os);
  return n + 4U;
}

}  // namespace cdli::dds
