// SPDX-License-Identifier: Apache-2.0
#include "cdli/bridge/dds_waiter.hpp"

#include <cstring>

#include "cdli/rt/periodic.hpp"

namespace cdli::bridge {

namespace {
constexpr dds_attach_t kGuardTag = 0;  // readers are tagged 1..kMaxReaders
}  // namespace

DdsWaiter::~DdsWaiter() {
  // Deleting the waitset detaches everything; conditions and the guard are deleted on their own.
  for (std::size_t i = 0; i < n_conditions_; ++i) (void)dds_delete(conditions_[i]);
  if (guard_ > 0) (void)dds_delete(guard_);
  if (waitset_ > 0) (void)dds_delete(waitset_);
}

std::string DdsWaiter::open() {
  waitset_ = dds_create_waitset(DDS_CYCLONEDDS_HANDLE);
  if (waitset_ < 0) return std::string("dds_create_waitset: ") + dds_strretcode(waitset_);
  guard_ = dds_create_guardcondition(DDS_CYCLONEDDS_HANDLE);
  if (guard_ < 0) return std::string("dds_create_guardcondition: ") + dds_strretcode(guard_);
  const dds_return_t rc = dds_waitset_attach(waitset_, guard_, kGuardTag);
  if (rc != DDS_RETCODE_OK) return std::string("dds_waitset_attach (guard): ") + dds_strretcode(rc);
  return {};
}

std::string DdsWaiter::add_reader(dds_entity_t reader, const char* what) {
  if (waitset_ <= 0) return "the waiter is not open";
  if (n_conditions_ >= conditions_.size()) return std::string("too many readers for the waitset at ") + what;
  const dds_entity_t c = dds_create_readcondition(reader, DDS_ANY_STATE);
  if (c < 0) return std::string("dds_create_readcondition (") + what + "): " + dds_strretcode(c);
  const dds_return_t rc = dds_waitset_attach(waitset_, c, static_cast<dds_attach_t>(n_conditions_ + 1U));
  if (rc != DDS_RETCODE_OK) {
    (void)dds_delete(c);
    return std::string("dds_waitset_attach (") + what + "): " + dds_strretcode(rc);
  }
  conditions_[n_conditions_++] = c;
  return {};
}

DdsWaiter::Wake DdsWaiter::wait_until(std::int64_t deadline_mono_ns) {
  if (stopped_.load(std::memory_order_acquire)) return Wake::kStop;
  const std::int64_t left_ns = deadline_mono_ns - rt::mono_ns();
  std::array<dds_attach_t, kMaxReaders + 1U> hit{};
  const dds_return_t n = dds_waitset_wait(waitset_, hit.data(), hit.size(), left_ns > 0 ? left_ns : 0);
  if (n < 0) {
    errors_.fetch_add(1U, std::memory_order_relaxed);
    error_ = std::string("dds_waitset_wait: ") + dds_strretcode(n);
    return Wake::kError;
  }
  if (stopped_.load(std::memory_order_acquire)) return Wake::kStop;
  if (n == 0) {
    timeouts_.fetch_add(1U, std::memory_order_relaxed);
    return Wake::kTimeout;
  }
  const std::size_t m = static_cast<std::size_t>(n) < hit.size() ? static_cast<std::size_t>(n) : hit.size();
  for (std::size_t i = 0; i < m; ++i) {
    if (hit[i] == kGuardTag) return Wake::kStop;
  }
  data_wakes_.fetch_add(1U, std::memory_order_relaxed);
  return Wake::kData;
}

void DdsWaiter::stop() {
  stopped_.store(true, std::memory_order_release);
  if (guard_ > 0) {
    const dds_return_t rc = dds_set_guardcondition(guard_, true);
    if (rc != DDS_RETCODE_OK) errors_.fetch_add(1U, std::memory_order_relaxed);  // the deadline still ends the wait
  }
}

int find_readers(dds_entity_t participant, const char* topic_name, dds_entity_t* out, std::size_t max) {
  std::array<dds_entity_t, 64> children{};
  const dds_return_t nc = dds_get_children(participant, children.data(), children.size());
  if (nc < 0) return nc;
  int found = 0;
  const std::size_t cn =
      static_cast<std::size_t>(nc) < children.size() ? static_cast<std::size_t>(nc) : children.size();
  for (std::size_t c = 0; c < cn; ++c) {
    std::array<dds_entity_t, 64> grand{};
    const dds_return_t ng = dds_get_children(children[c], grand.data(), grand.size());
    if (ng <= 0) continue;  // a topic or an empty publisher/subscriber
    const std::size_t gn = static_cast<std::size_t>(ng) < grand.size() ? static_cast<std::size_t>(ng) : grand.size();
    for (std::size_t g = 0; g < gn; ++g) {
      if (dds_get_subscriber(grand[g]) <= 0) continue;  // not a reader (a writer)
      const dds_entity_t t = dds_get_topic(grand[g]);
      if (t <= 0) continue;
      std::array<char, 128> name{};
      if (dds_get_name(t, name.data(), name.size()) < 0) continue;
      if (std::strcmp(name.data(), topic_name) != 0) continue;
      if (static_cast<std::size_t>(found) < max) out[found] = grand[g];
      ++found;
    }
  }
  return found;
}

}  // namespace cdli::bridge
