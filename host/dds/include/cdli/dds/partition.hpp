// SPDX-License-Identifier: Apache-2.0
#pragma once
// The machine's partition (cdli/<machine>, issue: several machines on one network): a
// participant's publisher and subscriber in it. Shared by the Node and the contact topics.
#include <dds/dds.h>

#include <string>

namespace cdli::dds {

[[nodiscard]] inline std::string machine_partition(const std::string& machine) {
  return "cdli/" + machine;
}

// Creates the publisher and subscriber of `participant` in `partition`; an error text naming the
// failed call, or empty.
[[nodiscard]] inline std::string create_partitioned(dds_entity_t participant, const std::string& partition,
                                                    dds_entity_t& publisher, dds_entity_t& subscriber) {
  const char* parts[] = {partition.c_str()};
  dds_qos_t* pq = dds_create_qos();
  dds_qset_partition(pq, 1, parts);
  publisher = dds_create_publisher(participant, pq, nullptr);
  subscriber = dds_create_subscriber(participant, pq, nullptr);
  dds_delete_qos(pq);
  if (publisher < 0 || subscriber < 0) {
    return std::string("dds_create_publisher/subscriber: ") + dds_strretcode(publisher < 0 ? publisher : subscriber);
  }
  return {};
}

}  // namespace cdli::dds
