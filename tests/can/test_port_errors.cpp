// SPDX-License-Identifier: Apache-2.0
// A port that cannot be opened says which interface and how to fix it, on any kernel.
#include <gtest/gtest.h>

#include "can/can_backends.hpp"

TEST(PortErrors, MissingSocketCanInterfaceNamesItAndTheFix) {
  const auto r = cdli::can::open_port("socketcan:cdli-nosuch0");
  ASSERT_EQ(r.port, nullptr);
  EXPECT_NE(r.error.find("cdli-nosuch0"), std::string::npos) << r.error;
  // Either the kernel has no CAN (fix: modules or the UDP bus) or the interface is missing
  // (fix: ip link): both messages say what to do.
  const bool names_fix = (r.error.find("udp:") != std::string::npos) || (r.error.find("ip link") != std::string::npos);
  EXPECT_TRUE(names_fix) << r.error;
}

TEST(PortErrors, UnknownBackendListsTheValidForms) {
  const auto r = cdli::can::open_port("can0");
  ASSERT_EQ(r.port, nullptr);
  EXPECT_NE(r.error.find("socketcan:"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("udp:"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("mem:"), std::string::npos) << r.error;
}
