// SPDX-License-Identifier: Apache-2.0
#pragma once
// The contact-set and material topics on Cyclone DDS (C API). The subscriber lives in the
// soft-real-time thread: it takes samples, validates them into the foot's ContactInbox (which
// hands good ones to the 1 kHz cycle lock-free), and keeps the material table. The publisher is
// for the VEM stand-in and the tests.
#include <cstdint>
#include <string>

#include <dds/dds.h>

#include "ContactSet.h"
#include "cdli/haptics/contact_set.hpp"

namespace cdli::haptics {

inline constexpr const char* kContactTopic[2] = {"cdli_contacts_left", "cdli_contacts_right"};
inline constexpr const char* kMaterialTopic = "cdli_materials";

// Bytes the real serializer (XCDR2, as Cyclone writes @final types) produces for the sample,
// including the 4-byte encapsulation header.
std::uint32_t serialized_size(const cdli_haptics_msg_ContactSet& s);
std::uint32_t serialized_size(const cdli_haptics_msg_MaterialTable& s);

// Fills a wire sample from a ContactSet; the sample's sequences point into `storage`.
struct WireStorage {
  cdli_haptics_msg_Vec3f q[kMaxContacts];
  cdli_haptics_msg_Vec3f n[kMaxContacts];
  cdli_haptics_msg_Vec3f t[kMaxContacts];
  float b[kMaxContacts];
};
void to_wire(const ContactSet& in, WireStorage& storage, cdli_haptics_msg_ContactSet& out);

class ContactDds {
 public:
  ContactDds() = default;
  ContactDds(const ContactDds&) = delete;
  ContactDds& operator=(const ContactDds&) = delete;
  ~ContactDds();
  // Opens a participant on `domain` with both feet's topics, in the machine's partition
  // "cdli/<machine>" (as dds::Node: two CDLIs on one network and domain do not see each other's
  // contacts); error is set on failure.
  bool open(dds_domainid_t domain, bool publisher, bool subscriber, std::string& error,
            const std::string& machine = "default");
  [[nodiscard]] const std::string& partition() const { return partition_; }
  // Publisher side.
  bool write(const cdli_haptics_msg_ContactSet& s);
  bool write(const cdli_haptics_msg_MaterialTable& t);
  // Subscriber side: take everything pending; returns the number of contact samples offered.
  int poll(ContactInbox& left, ContactInbox& right);
  [[nodiscard]] const MaterialTable& materials() const { return materials_; }
  [[nodiscard]] std::uint64_t table_rejects() const { return table_rejects_; }
  // Waits up to timeout_ms until a reader (or writer) is matched on the foot's topic.
  bool wait_matched(int foot, int timeout_ms);

 private:
  dds_entity_t participant_{0};
  dds_entity_t publisher_{0};
  dds_entity_t subscriber_{0};
  std::string partition_;
  dds_entity_t topic_[2]{0, 0};
  dds_entity_t mtopic_{0};
  dds_entity_t writer_[2]{0, 0};
  dds_entity_t mwriter_{0};
  dds_entity_t reader_[2]{0, 0};
  dds_entity_t mreader_{0};
  MaterialTable materials_{};
  std::uint64_t table_rejects_{0};
};

}  // namespace cdli::haptics
