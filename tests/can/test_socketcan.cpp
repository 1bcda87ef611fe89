// SPDX-License-Identifier: Apache-2.0
// SocketCAN backend tests. They need a kernel with CAN and these interfaces, which the VM made
// by scripts/vm/socketcan-vm.sh provides:
//   vcan0  up, MTU 72 (CAN FD)     vcan1  up, MTU 16 (classic only)     vcan2  down
// Run anywhere else (e.g. on a host kernel without AF_CAN) they FAIL on purpose: a silent skip
// would let a CI without the VM look green.

#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <string>
#include <thread>

#include "can/can_backends.hpp"

namespace cdli::can {
namespace {

using std::chrono::milliseconds;
using std::chrono::steady_clock;

constexpr const char* kFdIf = "vcan0";
constexpr const char* kClassicIf = "vcan1";
constexpr const char* kDownIf = "vcan2";
constexpr const char* kHowToRun =
    "these tests need vcan0 (mtu 72), vcan1 (mtu 16) and vcan2 (down) in a kernel with CAN: "
    "run them with scripts/vm/socketcan-vm.sh <build-dir>";

// Generous: under TCG emulation the whole VM runs an order of magnitude slower.
constexpr milliseconds kTimeout{2000};

std::string sysfs(const std::string& ifname, const char* attr) {
  std::ifstream in("/sys/class/net/" + ifname + "/" + attr);
  std::string value;
  std::getline(in, value);
  return value;
}

Frame make_frame(std::uint32_t id, std::uint8_t len, std::uint8_t flags, std::uint8_t seed = 0U) {
  Frame f;
  f.id = id;
  f.len = len;
  f.flags = flags;
  // len may be deliberately invalid (> 64): fill only what the frame has room for.
  for (std::uint8_t i = 0U; (i < len) && (i < kMaxFdLen); ++i) {
    f.data[i] = static_cast<std::uint8_t>((i * 7U) + seed + 1U);
  }
  return f;
}

// Polls a non-blocking port until a frame arrives or the timeout passes.
PortStatus receive_within(CanPort& port, Frame& out, milliseconds timeout = kTimeout) {
  const auto deadline = steady_clock::now() + timeout;
  for (;;) {
    const PortStatus s = port.receive(out);
    if ((s != PortStatus::kWouldBlock) || (steady_clock::now() >= deadline)) {
      return s;
    }
    std::this_thread::sleep_for(milliseconds(1));
  }
}

::testing::AssertionResult same_frame(const Frame& want, const Frame& got) {
  if ((want.id != got.id) || (want.len != got.len) || (want.flags != got.flags)) {
    return ::testing::AssertionFailure() << "want id=0x" << std::hex << want.id << " len=" << std::dec << int{want.len}
                                         << " flags=" << int{want.flags} << ", got id=0x" << std::hex << got.id
                                         << " len=" << std::dec << int{got.len} << " flags=" << int{got.flags};
  }
  if (std::memcmp(want.data, got.data, want.len) != 0) {
    return ::testing::AssertionFailure() << "payload differs (len " << int{want.len} << ")";
  }
  return ::testing::AssertionSuccess();
}

// Frames on one vcan are delivered in order, so "the next frame rx sees is the sentinel" proves
// that nothing sent before the sentinel reached rx. The sentinel must pass rx's filters.
::testing::AssertionResult next_is_sentinel(CanPort& sender, CanPort& rx, std::uint32_t sentinel_id = 0x7FFU) {
  const Frame sentinel = make_frame(sentinel_id, 1U, kFlagNone, 0xA5U);
  const PortStatus sent = sender.send(sentinel);
  if (sent != PortStatus::kOk) {
    return ::testing::AssertionFailure() << "sentinel send: " << to_string(sent);
  }
  Frame got;
  const PortStatus s = receive_within(rx, got);
  if (s != PortStatus::kOk) {
    return ::testing::AssertionFailure() << "sentinel not received: " << to_string(s);
  }
  if (got.id != sentinel_id) {
    return ::testing::AssertionFailure() << "unexpected frame 0x" << std::hex << got.id << " before the sentinel";
  }
  return ::testing::AssertionSuccess();
}

std::unique_ptr<CanPort> open_ok(const char* ifname) {
  OpenResult r = open_socketcan(ifname);
  EXPECT_NE(r.port, nullptr) << r.error << "\n" << kHowToRun;
  EXPECT_TRUE(r.error.empty()) << r.error;
  return std::move(r.port);
}

// A plain raw socket on vcan0 that writes what CanPort refuses to: foreign and malformed frames,
// and error frames (vcan delivers userspace-written error frames to error-filter sockets, which
// is how a controller's state changes are simulated here).
class RawInjector {
 public:
  RawInjector() {
    fd_ = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
    if (fd_ < 0) {
      return;
    }
    const int on = 1;
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = static_cast<int>(::if_nametoindex(kFdIf));
    if ((::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof(on)) != 0) ||
        (::bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0)) {
      static_cast<void>(::close(fd_));
      fd_ = -1;
    }
  }
  ~RawInjector() {
    if (fd_ >= 0) {
      static_cast<void>(::close(fd_));
    }
  }
  RawInjector(const RawInjector&) = delete;
  RawInjector& operator=(const RawInjector&) = delete;

  [[nodiscard]] bool ok() const { return fd_ >= 0; }

  [[nodiscard]] bool classic(canid_t can_id, std::uint8_t len, std::uint8_t byte1 = 0U) const {
    can_frame cf{};
    cf.can_id = can_id;
    cf.len = len;
    cf.data[1] = byte1;
    return ::write(fd_, &cf, sizeof(cf)) == static_cast<ssize_t>(sizeof(cf));
  }
  [[nodiscard]] bool fd(canid_t can_id, std::uint8_t len) const {
    canfd_frame cfd{};
    cfd.can_id = can_id;
    cfd.len = len;
    return ::write(fd_, &cfd, sizeof(cfd)) == static_cast<ssize_t>(sizeof(cfd));
  }
  [[nodiscard]] bool error(canid_t classes, std::uint8_t ctrl = 0U) const {
    return classic(CAN_ERR_FLAG | classes, CAN_ERR_DLC, ctrl);
  }

 private:
  int fd_{-1};
};

// Drives port until its bus state becomes `want` (error frames are taken in by receive()).
::testing::AssertionResult reaches_state(CanPort& port, BusState want) {
  const auto deadline = steady_clock::now() + kTimeout;
  while (steady_clock::now() < deadline) {
    Frame f;
    const PortStatus s = port.receive(f);
    if (s == PortStatus::kOk) {
      return ::testing::AssertionFailure() << "an error frame came out as data (id 0x" << std::hex << f.id << ")";
    }
    if (port.bus_state() == want) {
      return ::testing::AssertionSuccess();
    }
    std::this_thread::sleep_for(milliseconds(1));
  }
  return ::testing::AssertionFailure() << "state is " << to_string(port.bus_state()) << ", want " << to_string(want);
}

// ---------------------------------------------------------------------------------------------

TEST(SocketCanEnvironment, VirtualInterfacesArePresent) {
  ASSERT_NE(::if_nametoindex(kFdIf), 0U) << "vcan0 is missing: " << kHowToRun;
  EXPECT_EQ(sysfs(kFdIf, "mtu"), "72") << kHowToRun;
  ASSERT_NE(::if_nametoindex(kClassicIf), 0U) << "vcan1 is missing: " << kHowToRun;
  EXPECT_EQ(sysfs(kClassicIf, "mtu"), "16") << kHowToRun;
  ASSERT_NE(::if_nametoindex(kDownIf), 0U) << "vcan2 is missing: " << kHowToRun;
  EXPECT_EQ(sysfs(kDownIf, "operstate"), "down") << kHowToRun;
}

class SocketCan : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_NE(::if_nametoindex(kFdIf), 0U) << "vcan0 is missing: " << kHowToRun;
    a_ = open_ok(kFdIf);
    b_ = open_ok(kFdIf);
    ASSERT_NE(a_, nullptr);
    ASSERT_NE(b_, nullptr);
  }

  std::unique_ptr<CanPort> a_;
  std::unique_ptr<CanPort> b_;
};

TEST_F(SocketCan, NameNamesTheInterface) {
  EXPECT_STREQ(a_->name(), "socketcan:vcan0");
}

TEST_F(SocketCan, ClassicFramesOfEveryLength) {
  for (std::uint8_t len = 0U; len <= kMaxClassicLen; ++len) {
    const Frame sent = make_frame(0x100U + len, len, kFlagNone, len);
    ASSERT_EQ(a_->send(sent), PortStatus::kOk) << "len " << int{len};
    Frame got;
    ASSERT_EQ(receive_within(*b_, got), PortStatus::kOk) << "len " << int{len};
    EXPECT_TRUE(same_frame(sent, got));
    EXPECT_FALSE(got.is_fd());
  }
  EXPECT_EQ(a_->counters().tx_frames, 9U);
  EXPECT_EQ(b_->counters().rx_frames, 9U);
}

TEST_F(SocketCan, FdFramesOfEveryLengthKeepFdBrsAndEsi) {
  const std::uint8_t flag_sets[] = {kFlagFd, kFlagFd | kFlagBrs, kFlagFd | kFlagEsi, kFlagFd | kFlagBrs | kFlagEsi};
  std::uint64_t count = 0U;
  for (const std::uint8_t flags : flag_sets) {
    for (std::uint8_t dlc = 0U; dlc < 16U; ++dlc) {
      const std::uint8_t len = dlc_to_len(dlc);
      const Frame sent = make_frame(0x200U + dlc, len, flags, static_cast<std::uint8_t>(dlc + flags));
      ASSERT_EQ(a_->send(sent), PortStatus::kOk) << "dlc " << int{dlc} << " flags " << int{flags};
      Frame got;
      ASSERT_EQ(receive_within(*b_, got), PortStatus::kOk) << "dlc " << int{dlc};
      EXPECT_TRUE(same_frame(sent, got)) << "dlc " << int{dlc} << " flags " << int{flags};
      ++count;
    }
  }
  EXPECT_EQ(b_->counters().rx_frames, count);
  EXPECT_EQ(b_->counters().rx_invalid, 0U);
}

TEST_F(SocketCan, ReceivedFrameHasNoStaleBytes) {
  Frame got = make_frame(0x001U, kMaxFdLen, kFlagFd, 0x55U);  // full of old data
  ASSERT_EQ(a_->send(make_frame(0x010U, 2U, kFlagNone)), PortStatus::kOk);
  ASSERT_EQ(receive_within(*b_, got), PortStatus::kOk);
  for (std::size_t i = 2U; i < kMaxFdLen; ++i) {
    ASSERT_EQ(got.data[i], 0U) << "byte " << i;
  }
}

TEST_F(SocketCan, OwnFramesAreNotEchoedButOtherPortsSeeThem) {
  std::unique_ptr<CanPort> c = open_ok(kFdIf);
  ASSERT_NE(c, nullptr);
  const Frame sent = make_frame(0x321U, 8U, kFlagNone);
  ASSERT_EQ(a_->send(sent), PortStatus::kOk);
  Frame got;
  ASSERT_EQ(receive_within(*b_, got), PortStatus::kOk);
  EXPECT_TRUE(same_frame(sent, got));
  ASSERT_EQ(receive_within(*c, got), PortStatus::kOk);
  EXPECT_TRUE(same_frame(sent, got));
  // The sender itself must not see 0x321: the first frame it gets is b's sentinel.
  EXPECT_TRUE(next_is_sentinel(*b_, *a_));
  EXPECT_EQ(a_->counters().rx_frames, 1U);
}

TEST_F(SocketCan, FiltersSelectByIdAndMask) {
  const Filter filters[] = {{0x100U, 0x700U}, {0x7FFU, 0x7FFU}};  // 0x100..0x1FF, and the sentinel
  ASSERT_EQ(b_->set_filters(filters, 2U), PortStatus::kOk);
  ASSERT_EQ(a_->send(make_frame(0x223U, 1U, kFlagNone)), PortStatus::kOk);           // rejected
  ASSERT_EQ(a_->send(make_frame(0x123U, 1U, kFlagFd | kFlagBrs)), PortStatus::kOk);  // accepted
  ASSERT_EQ(a_->send(make_frame(0x000U, 1U, kFlagNone)), PortStatus::kOk);           // rejected
  Frame got;
  ASSERT_EQ(receive_within(*b_, got), PortStatus::kOk);
  EXPECT_EQ(got.id, 0x123U);
  EXPECT_EQ(got.flags, kFlagFd | kFlagBrs);
  EXPECT_TRUE(next_is_sentinel(*a_, *b_));
}

TEST_F(SocketCan, EmptyFilterSetAcceptsEverything) {
  const Filter only[] = {{0x7FFU, 0x7FFU}};
  ASSERT_EQ(b_->set_filters(only, 1U), PortStatus::kOk);
  ASSERT_EQ(b_->set_filters(nullptr, 0U), PortStatus::kOk);
  for (const std::uint32_t id : {0x000U, 0x123U, 0x555U, 0x7FEU}) {
    ASSERT_EQ(a_->send(make_frame(id, 0U, kFlagNone)), PortStatus::kOk);
    Frame got;
    ASSERT_EQ(receive_within(*b_, got), PortStatus::kOk) << std::hex << id;
    EXPECT_EQ(got.id, id);
  }
}

TEST_F(SocketCan, FilterThatNeedsBitsAboveElevenBitsMatchesNothing) {
  // filters_accept() semantics: (id & 0x800) can never equal 0x800 for an 11-bit ID. Truncating
  // the filter to 11 bits would wrongly make it accept everything.
  const Filter filters[] = {{0x800U, 0x800U}, {0x7FFU, 0x7FFU}};
  ASSERT_EQ(b_->set_filters(filters, 2U), PortStatus::kOk);
  ASSERT_EQ(a_->send(make_frame(0x000U, 0U, kFlagNone)), PortStatus::kOk);
  EXPECT_TRUE(next_is_sentinel(*a_, *b_));
}

TEST_F(SocketCan, TooManyFiltersAreRefused) {
  Filter many[kMaxFilters + 1U];
  for (std::size_t i = 0U; i < kMaxFilters + 1U; ++i) {
    many[i] = Filter{static_cast<std::uint32_t>(i), 0x7FFU};
  }
  EXPECT_EQ(b_->set_filters(many, kMaxFilters + 1U), PortStatus::kTooManyFilters);
  EXPECT_EQ(b_->set_filters(many, kMaxFilters), PortStatus::kOk);
}

TEST_F(SocketCan, FilterChangeAlsoAppliesToFramesAlreadyQueued) {
  ASSERT_EQ(a_->send(make_frame(0x050U, 1U, kFlagNone)), PortStatus::kOk);
  ASSERT_EQ(a_->send(make_frame(0x060U, 1U, kFlagNone)), PortStatus::kOk);
  std::this_thread::sleep_for(milliseconds(50));  // let both reach b's queue under the old (open) filter
  const Filter filters[] = {{0x060U, 0x7FFU}, {0x7FFU, 0x7FFU}};
  ASSERT_EQ(b_->set_filters(filters, 2U), PortStatus::kOk);
  Frame got;
  ASSERT_EQ(receive_within(*b_, got), PortStatus::kOk);
  EXPECT_EQ(got.id, 0x060U);
  EXPECT_EQ(b_->counters().rx_filtered, 1U);
}

TEST_F(SocketCan, InvalidFramesAreRefusedAndCounted) {
  EXPECT_EQ(a_->send(make_frame(0x800U, 1U, kFlagNone)), PortStatus::kInvalidFrame);  // 12-bit ID
  EXPECT_EQ(a_->send(make_frame(0x100U, 9U, kFlagNone)), PortStatus::kInvalidFrame);  // classic > 8
  EXPECT_EQ(a_->send(make_frame(0x100U, 4U, kFlagBrs)), PortStatus::kInvalidFrame);   // BRS on classic
  EXPECT_EQ(a_->send(make_frame(0x100U, 13U, kFlagFd)), PortStatus::kInvalidFrame);   // no such DLC
  EXPECT_EQ(a_->send(make_frame(0x100U, 65U, kFlagFd)), PortStatus::kInvalidFrame);   // too long
  EXPECT_EQ(a_->counters().tx_invalid, 5U);
  EXPECT_EQ(a_->counters().tx_frames, 0U);
  EXPECT_TRUE(next_is_sentinel(*a_, *b_));  // and none of them reached the bus
}

TEST_F(SocketCan, ForeignAndMalformedFramesAreDroppedAndCounted) {
  const RawInjector raw;
  ASSERT_TRUE(raw.ok()) << std::strerror(errno);
  ASSERT_TRUE(raw.classic(CAN_EFF_FLAG | 0x123U, 2U)) << "extended frame: " << std::strerror(errno);
  ASSERT_TRUE(raw.classic(CAN_RTR_FLAG | 0x123U, 0U)) << "remote frame: " << std::strerror(errno);
  ASSERT_TRUE(raw.fd(0x124U, 13U)) << "FD len 13: " << std::strerror(errno);
  ASSERT_TRUE(raw.classic(0x125U, 3U));
  Frame got;
  ASSERT_EQ(receive_within(*b_, got), PortStatus::kOk);
  EXPECT_EQ(got.id, 0x125U);
  EXPECT_EQ(got.len, 3U);
  EXPECT_EQ(b_->counters().rx_invalid, 3U);
  EXPECT_EQ(b_->counters().rx_frames, 1U);
}

TEST_F(SocketCan, ReceiveQueueOverflowIsCounted) {
  // b does not read while a floods; the socket queue (~200 KB) overflows. The kernel reports
  // drops with the next frame it does queue, hence the sentinel after draining.
  constexpr int kFlood = 3000;
  std::uint64_t sent = 0U;
  for (int i = 0; i < kFlood; ++i) {
    const PortStatus s = a_->send(make_frame(0x300U, kMaxFdLen, kFlagFd | kFlagBrs, static_cast<std::uint8_t>(i)));
    ASSERT_TRUE((s == PortStatus::kOk) || (s == PortStatus::kWouldBlock)) << to_string(s);
    sent += (s == PortStatus::kOk) ? 1U : 0U;
  }
  std::uint64_t received = 0U;
  Frame got;
  while (receive_within(*b_, got, milliseconds(200)) == PortStatus::kOk) {
    ++received;
  }
  ASSERT_TRUE(next_is_sentinel(*a_, *b_));
  EXPECT_GT(b_->counters().rx_overflow, 0U);
  EXPECT_EQ(received + b_->counters().rx_overflow, sent)
      << "received " << received << ", overflow " << b_->counters().rx_overflow;
}

TEST_F(SocketCan, ErrorFramesDriveBusStateAndAreNeverData) {
  const RawInjector raw;
  ASSERT_TRUE(raw.ok()) << std::strerror(errno);
  EXPECT_EQ(a_->bus_state(), BusState::kErrorActive);

  ASSERT_TRUE(raw.error(CAN_ERR_CRTL, CAN_ERR_CRTL_TX_WARNING)) << std::strerror(errno);
  EXPECT_TRUE(reaches_state(*a_, BusState::kErrorWarning));

  ASSERT_TRUE(raw.error(CAN_ERR_CRTL, CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE));
  EXPECT_TRUE(reaches_state(*a_, BusState::kErrorPassive));
  EXPECT_EQ(a_->counters().error_passive_events, 1U);

  ASSERT_TRUE(raw.error(CAN_ERR_BUSOFF));
  EXPECT_TRUE(reaches_state(*a_, BusState::kBusOff));
  EXPECT_EQ(a_->counters().bus_off_events, 1U);
  EXPECT_EQ(a_->send(make_frame(0x100U, 1U, kFlagNone)), PortStatus::kBusOff);
  EXPECT_EQ(a_->counters().tx_frames, 0U);

  ASSERT_TRUE(raw.error(CAN_ERR_RESTARTED));
  EXPECT_TRUE(reaches_state(*a_, BusState::kErrorActive));
  EXPECT_EQ(a_->send(make_frame(0x100U, 1U, kFlagNone)), PortStatus::kOk);

  // Protocol errors are counted without changing the state; CRTL_ACTIVE reports recovery.
  ASSERT_TRUE(raw.error(CAN_ERR_PROT | CAN_ERR_BUSERROR));
  ASSERT_TRUE(raw.error(CAN_ERR_CRTL, CAN_ERR_CRTL_RX_WARNING));
  EXPECT_TRUE(reaches_state(*a_, BusState::kErrorWarning));
  ASSERT_TRUE(raw.error(CAN_ERR_CRTL, CAN_ERR_CRTL_ACTIVE));
  EXPECT_TRUE(reaches_state(*a_, BusState::kErrorActive));
  EXPECT_EQ(a_->counters().error_frames, 7U);
  EXPECT_EQ(a_->counters().error_passive_events, 1U);
  EXPECT_EQ(a_->counters().bus_off_events, 1U);

  // b saw the same error frames and the one data frame a sent after the restart, nothing else.
  Frame got;
  ASSERT_EQ(receive_within(*b_, got), PortStatus::kOk);
  EXPECT_EQ(got.id, 0x100U);
  EXPECT_TRUE(next_is_sentinel(*a_, *b_));
  EXPECT_EQ(b_->counters().error_frames, 7U);
  EXPECT_EQ(b_->bus_state(), BusState::kErrorActive);
}

TEST_F(SocketCan, BusOffIsNoticedByASendOnlyPort) {
  const RawInjector raw;
  ASSERT_TRUE(raw.ok()) << std::strerror(errno);
  ASSERT_TRUE(raw.error(CAN_ERR_BUSOFF));
  // a never calls receive(): send() alone must pick up the bus-off.
  const auto deadline = steady_clock::now() + kTimeout;
  PortStatus s = PortStatus::kOk;
  while ((s != PortStatus::kBusOff) && (steady_clock::now() < deadline)) {
    std::this_thread::sleep_for(milliseconds(5));
    s = a_->send(make_frame(0x101U, 0U, kFlagNone));
  }
  EXPECT_EQ(s, PortStatus::kBusOff);
  EXPECT_EQ(a_->bus_state(), BusState::kBusOff);
  ASSERT_TRUE(raw.error(CAN_ERR_RESTARTED));
}

// ---------------------------------------------------------------------------------------------

TEST(SocketCanOpen, MissingInterfaceNamesItAndTheFix) {
  const OpenResult r = open_socketcan("cdlinope0");
  ASSERT_EQ(r.port, nullptr);
  EXPECT_NE(r.error.find("interface 'cdlinope0' not found"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("ip link set cdlinope0 up type can"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("type vcan"), std::string::npos) << r.error;
}

TEST(SocketCanOpen, DownInterfaceNamesItAndTheFix) {
  const OpenResult r = open_socketcan(kDownIf);
  ASSERT_EQ(r.port, nullptr);
  EXPECT_NE(r.error.find("'vcan2' is down"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("ip link set vcan2 up"), std::string::npos) << r.error;
}

TEST(SocketCanOpen, NonCanInterfaceIsRefused) {
  const OpenResult r = open_socketcan("lo");
  ASSERT_EQ(r.port, nullptr);
  EXPECT_NE(r.error.find("'lo' is not a CAN interface"), std::string::npos) << r.error;
}

TEST(SocketCanOpen, BadNamesAreRefused) {
  for (const char* bad : {"", "a-name-far-too-long-for-linux", "can/0"}) {
    const OpenResult r = open_socketcan(bad);
    ASSERT_EQ(r.port, nullptr) << bad;
    EXPECT_NE(r.error.find("invalid interface name"), std::string::npos) << r.error;
  }
}

TEST(SocketCanClassicOnly, RefusesFdFramesAndCarriesClassicOnes) {
  std::unique_ptr<CanPort> a = open_ok(kClassicIf);
  std::unique_ptr<CanPort> b = open_ok(kClassicIf);
  ASSERT_NE(a, nullptr);
  ASSERT_NE(b, nullptr);
  EXPECT_EQ(a->send(make_frame(0x111U, 8U, kFlagFd)), PortStatus::kInvalidFrame);
  EXPECT_EQ(a->send(make_frame(0x111U, 64U, kFlagFd | kFlagBrs)), PortStatus::kInvalidFrame);
  EXPECT_EQ(a->counters().tx_invalid, 2U);
  EXPECT_EQ(a->counters().io_errors, 0U);
  const Frame sent = make_frame(0x112U, 8U, kFlagNone);
  ASSERT_EQ(a->send(sent), PortStatus::kOk);
  Frame got;
  ASSERT_EQ(receive_within(*b, got), PortStatus::kOk);
  EXPECT_TRUE(same_frame(sent, got));
}

// ---------------------------------------------------------------------------------------------
// Interop with can-utils, when the VM image carries them: our frames must look to the standard
// tools exactly as theirs look to us.

bool have_can_utils() {
  return (::access("/usr/bin/cansend", X_OK) == 0) && (::access("/usr/bin/candump", X_OK) == 0);
}

TEST_F(SocketCan, CansendFramesArriveIntact) {
  if (!have_can_utils()) {
    GTEST_SKIP() << "can-utils not in this image";
  }
  ASSERT_EQ(std::system("/usr/bin/cansend vcan0 123##1DEADBEEF0102030405060708"), 0);
  Frame got;
  ASSERT_EQ(receive_within(*b_, got), PortStatus::kOk);
  Frame want;
  want.id = 0x123U;
  want.len = 12U;
  want.flags = kFlagFd | kFlagBrs;
  const std::uint8_t bytes[] = {0xDE, 0xAD, 0xBE, 0xEF, 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x08};
  std::memcpy(want.data, bytes, sizeof(bytes));
  EXPECT_TRUE(same_frame(want, got));
  ASSERT_EQ(std::system("/usr/bin/cansend vcan0 456#0011"), 0);
  ASSERT_EQ(receive_within(*b_, got), PortStatus::kOk);
  EXPECT_EQ(got.id, 0x456U);
  EXPECT_EQ(got.flags, kFlagNone);
  EXPECT_EQ(got.len, 2U);
}

TEST_F(SocketCan, CandumpSeesOurFrames) {
  if (!have_can_utils()) {
    GTEST_SKIP() << "can-utils not in this image";
  }
  FILE* dump = ::popen("/usr/bin/candump -L -n 1 -T 10000 vcan0,321:7FF", "r");
  ASSERT_NE(dump, nullptr) << std::strerror(errno);
  // candump needs a moment to start and bind; keep sending until it has seen one frame.
  std::atomic<bool> done{false};
  std::thread sender([&] {
    const Frame f = make_frame(0x321U, 3U, kFlagFd | kFlagBrs, 0x10U);
    for (int i = 0; (i < 200) && !done.load(); ++i) {
      static_cast<void>(a_->send(f));
      std::this_thread::sleep_for(milliseconds(50));
    }
  });
  char line[256] = {};
  const bool got_line = std::fgets(line, sizeof(line), dump) != nullptr;
  done.store(true);
  sender.join();
  const int rc = ::pclose(dump);
  ASSERT_TRUE(got_line) << "candump printed nothing";
  EXPECT_EQ(rc, 0);
  // Log format: "(seconds) vcan0 321##<flags>11181F": id, FD marker, flags nibble, payload.
  // The nibble has BRS (1) and, on kernels that mark FD frames themselves, FDF (4).
  const std::string text(line);
  const std::size_t at = text.find("vcan0 321##");
  ASSERT_NE(at, std::string::npos) << text;
  const std::string rest = text.substr(at + 11U);
  EXPECT_TRUE((rest.rfind("111181F", 0) == 0) || (rest.rfind("511181F", 0) == 0)) << text;
}

}  // namespace
}  // namespace cdli::can
