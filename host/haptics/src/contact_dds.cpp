// SPDX-License-Identifier: Apache-2.0
#include "cdli/haptics/contact_dds.hpp"

#include "cdli/dds/partition.hpp"

#include <dds/ddsi/ddsi_cdrstream.h>

#include <chrono>
#include <thread>

namespace cdli::haptics {

namespace {

std::uint32_t stream_size(const void* sample, const dds_topic_descriptor_t& desc) {
  dds_ostream_t os;
  dds_ostream_init(&os, 0, CDR_ENC_VERSION_2);
  (void)dds_stream_write(&os, static_cast<const char*>(sample), desc.m_ops);
  const std::uint32_t n = os.m_index;
  dds_ostream_fini(&os);
  return n + 4U;  // encapsulation header
}

cdli_haptics_msg_Vec3f f3(const Vec3& v) {
  return {static_cast<float>(v.x()), static_cast<float>(v.y()), static_cast<float>(v.z())};
}

}  // namespace

std::uint32_t serialized_size(const cdli_haptics_msg_ContactSet& s) {
  return stream_size(&s, cdli_haptics_msg_ContactSet_desc);
}
std::uint32_t serialized_size(const cdli_haptics_msg_MaterialTable& s) {
  return stream_size(&s, cdli_haptics_msg_MaterialTable_desc);
}

void to_wire(const ContactSet& in, WireStorage& st, cdli_haptics_msg_ContactSet& out) {
  out = cdli_haptics_msg_ContactSet{};
  out.seq = in.seq;
  out.stamp_ns = in.stamp_ns;
  out.foot = in.foot;
  out.object_id = in.object_id;
  out.material_id = in.material.id;
  const int n = in.count < kMaxContacts ? in.count : kMaxContacts;
  for (int i = 0; i < n; ++i) {
    const ContactPoint& p = in.points[static_cast<std::size_t>(i)];
    st.q[i] = f3(p.q_PF);
    st.n[i] = f3(p.n_PF);
    st.t[i] = f3(p.t_PF);
    st.b[i] = static_cast<float>(p.penetration_m);
  }
  const auto len = static_cast<std::uint32_t>(n);
  out.points_PF = {kMaxContacts, len, st.q, false};
  out.normals_PF = {kMaxContacts, len, st.n, false};
  out.tangents_PF = {kMaxContacts, len, st.t, false};
  out.penetrations_m = {kMaxContacts, len, st.b, false};
}

ContactDds::~ContactDds() {
  if (participant_ > 0) (void)dds_delete(participant_);
}

bool ContactDds::open(dds_domainid_t domain, bool publisher, bool subscriber, std::string& error,
                      const std::string& machine) {
  participant_ = dds_create_participant(domain, nullptr, nullptr);
  if (participant_ < 0) {
    error = std::string("dds_create_participant: ") + dds_strretcode(participant_);
    return false;
  }
  partition_ = dds::machine_partition(machine);
  error = dds::create_partitioned(participant_, partition_, publisher_, subscriber_);
  if (!error.empty()) return false;
  dds_qos_t* cq = dds_create_qos();
  dds_qset_reliability(cq, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_history(cq, DDS_HISTORY_KEEP_LAST, 4);
  dds_qos_t* mq = dds_create_qos();
  dds_qset_reliability(mq, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_durability(mq, DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_history(mq, DDS_HISTORY_KEEP_LAST, 1);
  bool ok = true;
  for (int f = 0; f < 2 && ok; ++f) {
    topic_[f] = dds_create_topic(participant_, &cdli_haptics_msg_ContactSet_desc, kContactTopic[f], cq, nullptr);
    ok = topic_[f] > 0;
    if (ok && publisher) ok = (writer_[f] = dds_create_writer(publisher_, topic_[f], cq, nullptr)) > 0;
    if (ok && subscriber) ok = (reader_[f] = dds_create_reader(subscriber_, topic_[f], cq, nullptr)) > 0;
  }
  if (ok)
    ok = (mtopic_ = dds_create_topic(participant_, &cdli_haptics_msg_MaterialTable_desc, kMaterialTopic, mq, nullptr)) >
         0;
  if (ok && publisher) ok = (mwriter_ = dds_create_writer(publisher_, mtopic_, mq, nullptr)) > 0;
  if (ok && subscriber) ok = (mreader_ = dds_create_reader(subscriber_, mtopic_, mq, nullptr)) > 0;
  dds_delete_qos(cq);
  dds_delete_qos(mq);
  if (!ok) error = "dds: cannot create the contact topics, readers or writers";
  return ok;
}

bool ContactDds::write(const cdli_haptics_msg_ContactSet& s) {
  if (s.foot > 1 || writer_[s.foot] <= 0) return false;
  return dds_write(writer_[s.foot], &s) == DDS_RETCODE_OK;
}

bool ContactDds::write(const cdli_haptics_msg_MaterialTable& t) {
  return mwriter_ > 0 && dds_write(mwriter_, &t) == DDS_RETCODE_OK;
}

int ContactDds::poll(ContactInbox& left, ContactInbox& right) {
  constexpr int kBatch = 8;
  void* ptrs[kBatch] = {};
  dds_sample_info_t info[kBatch];
  if (mreader_ > 0) {
    const dds_return_t n = dds_take(mreader_, ptrs, info, kBatch, kBatch);
    for (int i = 0; i < n; ++i) {
      if (!info[i].valid_data) continue;
      MaterialTable t;
      if (convert(*static_cast<const cdli_haptics_msg_MaterialTable*>(ptrs[i]), t) == Reject::kNone) {
        materials_ = t;
      } else {
        ++table_rejects_;
      }
    }
    if (n > 0) (void)dds_return_loan(mreader_, ptrs, n);
  }
  int offered = 0;
  ContactInbox* inbox[2] = {&left, &right};
  for (int f = 0; f < 2; ++f) {
    if (reader_[f] <= 0) continue;
    for (auto& p : ptrs) p = nullptr;
    const dds_return_t n = dds_take(reader_[f], ptrs, info, kBatch, kBatch);
    for (int i = 0; i < n; ++i) {
      if (!info[i].valid_data) continue;
      (void)inbox[f]->offer(*static_cast<const cdli_haptics_msg_ContactSet*>(ptrs[i]), materials_);
      ++offered;
    }
    if (n > 0) (void)dds_return_loan(reader_[f], ptrs, n);
  }
  return offered;
}

bool ContactDds::wait_matched(int foot, int timeout_ms) {
  const dds_entity_t e = writer_[foot] > 0 ? writer_[foot] : reader_[foot];
  if (e <= 0) return false;
  for (int waited = 0; waited < timeout_ms; waited += 10) {
    if (writer_[foot] > 0) {
      dds_publication_matched_status_t st;
      if (dds_get_publication_matched_status(e, &st) == DDS_RETCODE_OK && st.current_count > 0) return true;
    } else {
      dds_subscription_matched_status_t st;
      if (dds_get_subscription_matched_status(e, &st) == DDS_RETCODE_OK && st.current_count > 0) return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

}  // namespace cdli::haptics
