// SPDX-License-Identifier: Apache-2.0
#pragma once
// A real ReelLink (the host's side of one bus) on an in-memory bus, and a second port on the same
// bus that sends it frames encoded by hand with the codec: the reels and every other sender.
#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "can/can_backends.hpp"
#include "cdli/control/reel_link.hpp"
#include "cdli/protocol/protocol.hpp"

namespace cdli::bridge_test {

struct ReelLinkRig {
  std::unique_ptr<can::CanPort> host;
  std::unique_ptr<can::CanPort> bus;
  control::ReelLink link;
  explicit ReelLinkRig(const std::string& spec)
      : host(can::open_port(spec).port),
        bus(can::open_port(spec).port),
        link(*host, control::ReelLinkConfig{0, 0, 4, true, false, 0x1234}) {}
  template <typename T>
  void send(const T& m, std::uint8_t node, std::uint16_t epoch) {
    can::Frame f;
    ASSERT_TRUE(protocol::encode(m, node, epoch, f).ok());
    ASSERT_EQ(bus->send(f), can::PortStatus::kOk);
  }
};

}  // namespace cdli::bridge_test
