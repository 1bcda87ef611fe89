// SPDX-License-Identifier: Apache-2.0
// SocketCAN backend tests. They need a kernel with CAN and these interfaces, which the VM made
// by scripts/vm/socketcan-vm.sh provides:
//   vcan0  up, MTU 72 (CAN FD)     vcan1  up, MTU 16 (classic only)     vcan2  down
// plus the slcan module, can-utils' cansend/candump and /dev/pts (the tests make their own
// slcan interface, a real can-dev device whose controller state they drive through a pty).
// Run anywhere else (e.g. on a host kernel without AF_CAN) they FAIL on purpose: a silent skip
// would let a CI without the VM look green.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <linux/tty.h>
#include <net/if.h>
#include <poll.h>
#include <sched.h>
#include <sys/ioctl.h>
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

// Generous: under TCG emulation the whole VM runs an order of magnitude slower (and ASan adds
// its own factor on top).
constexpr milliseconds kTimeout{4000};

// Sum over CPUs of /proc/net/softnet_stat's second column: frames dropped because a CPU's
// input backlog was full, before any socket saw them (so SO_RXQ_OVFL cannot count them).
// System-wide, hence an upper bound on this test's share. 0 when unreadable.
std::uint64_t softnet_dropped() {
  std::ifstream in("/proc/net/softnet_stat");
  std::uint64_t total = 0U;
  std::string processed;
  std::string dropped;
  std::string rest;
  while (in >> processed >> dropped && std::getline(in, rest)) {
    total += std::stoull(dropped, nullptr, 16);
  }
  return total;
}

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
    fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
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

// A refused set_filters() leaves the previous set in force, in the kernel and in software.
TEST_F(SocketCan, TooManyFiltersAreRefusedAndTheOldSetSurvives) {
  const Filter only[] = {{0x123U, 0x7FFU}, {0x7FFU, 0x7FFU}};  // and the sentinel
  ASSERT_EQ(b_->set_filters(only, 2U), PortStatus::kOk);
  Filter many[kMaxFilters + 1U];
  for (std::size_t i = 0U; i < kMaxFilters + 1U; ++i) {
    many[i] = Filter{0U, 0U};  // accept-all, had it been installed
  }
  EXPECT_EQ(b_->set_filters(many, kMaxFilters + 1U), PortStatus::kTooManyFilters);
  EXPECT_EQ(b_->set_filters(nullptr, 1U), PortStatus::kInvalidFrame);
  EXPECT_EQ(b_->set_filters(nullptr, kMaxFilters), PortStatus::kInvalidFrame);
  ASSERT_EQ(a_->send(make_frame(0x124U, 1U, kFlagNone)), PortStatus::kOk);
  ASSERT_EQ(a_->send(make_frame(0x123U, 1U, kFlagNone)), PortStatus::kOk);
  Frame got;
  ASSERT_EQ(receive_within(*b_, got), PortStatus::kOk);
  EXPECT_EQ(got.id, 0x123U);
  EXPECT_TRUE(next_is_sentinel(*a_, *b_));
  EXPECT_EQ(b_->counters().io_errors, 0U);

  for (std::size_t i = 0U; i < kMaxFilters; ++i) {
    many[i] = Filter{static_cast<std::uint32_t>(0x400U + i), 0x7FFU};
  }
  many[kMaxFilters - 1U] = Filter{0x7FFU, 0x7FFU};
  ASSERT_EQ(b_->set_filters(many, kMaxFilters), PortStatus::kOk);           // exactly the maximum is fine
  ASSERT_EQ(a_->send(make_frame(0x123U, 1U, kFlagNone)), PortStatus::kOk);  // no longer wanted
  ASSERT_EQ(a_->send(make_frame(0x402U, 1U, kFlagNone)), PortStatus::kOk);
  ASSERT_EQ(receive_within(*b_, got), PortStatus::kOk);
  EXPECT_EQ(got.id, 0x402U);
}

// Keeps the calling thread on one CPU for a scope: the frames one thread sends then go through
// one CPU's backlog, in order, so "a later frame arrived" implies "the earlier ones did".
class PinnedToThisCpu {
 public:
  PinnedToThisCpu() {
    ok_ = ::sched_getaffinity(0, sizeof(saved_), &saved_) == 0;
    const int cpu = ::sched_getcpu();
    if (ok_ && (cpu >= 0)) {
      cpu_set_t one;
      CPU_ZERO(&one);
      CPU_SET(static_cast<std::size_t>(cpu), &one);
      ok_ = ::sched_setaffinity(0, sizeof(one), &one) == 0;
    }
  }
  ~PinnedToThisCpu() {
    if (ok_) {
      static_cast<void>(::sched_setaffinity(0, sizeof(saved_), &saved_));  // best effort
    }
  }
  PinnedToThisCpu(const PinnedToThisCpu&) = delete;
  PinnedToThisCpu& operator=(const PinnedToThisCpu&) = delete;
  [[nodiscard]] bool ok() const { return ok_; }

 private:
  cpu_set_t saved_{};
  bool ok_{false};
};

// Frames already queued when the filters change are filtered again in software. Whether they are
// queued is not left to a sleep: the kernel hands each frame to every socket on the interface in
// one pass and takes frames from one CPU's backlog in order, so once witness c has seen the
// marker sent after them, b's queue holds both (and the marker).
TEST_F(SocketCan, FilterChangeAlsoAppliesToFramesAlreadyQueued) {
  const PinnedToThisCpu pin;
  ASSERT_TRUE(pin.ok()) << std::strerror(errno);
  std::unique_ptr<CanPort> c = open_ok(kFdIf);
  ASSERT_NE(c, nullptr);
  ASSERT_EQ(a_->send(make_frame(0x050U, 1U, kFlagNone)), PortStatus::kOk);
  ASSERT_EQ(a_->send(make_frame(0x060U, 1U, kFlagNone)), PortStatus::kOk);
  ASSERT_EQ(a_->send(make_frame(0x070U, 1U, kFlagNone)), PortStatus::kOk);  // the marker
  Frame got;
  for (const std::uint32_t id : {0x050U, 0x060U, 0x070U}) {
    ASSERT_EQ(receive_within(*c, got), PortStatus::kOk);
    ASSERT_EQ(got.id, id);
  }
  const Filter filters[] = {{0x060U, 0x7FFU}, {0x7FFU, 0x7FFU}};
  ASSERT_EQ(b_->set_filters(filters, 2U), PortStatus::kOk);
  ASSERT_EQ(receive_within(*b_, got), PortStatus::kOk);
  EXPECT_EQ(got.id, 0x060U);
  EXPECT_EQ(b_->counters().rx_filtered, 1U);  // 0x050, queued under the open filter
  EXPECT_TRUE(next_is_sentinel(*a_, *b_));
  EXPECT_EQ(b_->counters().rx_filtered, 2U);  // and the marker
  EXPECT_EQ(b_->counters().rx_frames, 2U);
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
  // drops with the next frame it does queue, hence the sentinel after draining. Frames the
  // softnet backlog dropped never reach a socket and are only in /proc/net/softnet_stat.
  constexpr int kFlood = 3000;
  const std::uint64_t softnet_before = softnet_dropped();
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
  const std::uint64_t softnet = softnet_dropped() - softnet_before;
  const std::uint64_t overflow = b_->counters().rx_overflow;
  std::printf("[ overflow ] sent %llu, received %llu, rx_overflow %llu, softnet backlog drops %llu\n",
              static_cast<unsigned long long>(sent), static_cast<unsigned long long>(received),
              static_cast<unsigned long long>(overflow), static_cast<unsigned long long>(softnet));
  EXPECT_GT(overflow, 0U);
  EXPECT_LE(received + overflow, sent) << "received " << received << ", overflow " << overflow;
  // Exact when the backlog dropped nothing; otherwise at most `softnet` frames may be missing.
  EXPECT_GE(received + overflow + softnet, sent)
      << "received " << received << " + overflow " << overflow << " + softnet drops " << softnet << " < sent " << sent;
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
  EXPECT_EQ(a_->send(make_frame(0x100U, 1U, kFlagNone)), PortStatus::kBusOff);
  EXPECT_EQ(a_->counters().tx_frames, 0U);
  EXPECT_EQ(a_->counters().tx_bus_off, 2U);
  EXPECT_EQ(a_->counters().tx_would_block, 0U);

  ASSERT_TRUE(raw.error(CAN_ERR_RESTARTED));
  EXPECT_TRUE(reaches_state(*a_, BusState::kErrorActive));
  EXPECT_EQ(a_->send(make_frame(0x100U, 1U, kFlagNone)), PortStatus::kOk);
  EXPECT_EQ(a_->counters().tx_bus_off, 2U);

  // Bus errors are not even delivered (they flood and carry no state); a frame that carries a
  // state change as well (CRTL) is. CRTL_ACTIVE reports recovery.
  ASSERT_TRUE(raw.error(CAN_ERR_PROT | CAN_ERR_BUSERROR));
  ASSERT_TRUE(raw.error(CAN_ERR_CRTL | CAN_ERR_PROT | CAN_ERR_BUSERROR, CAN_ERR_CRTL_RX_WARNING));
  EXPECT_TRUE(reaches_state(*a_, BusState::kErrorWarning));
  ASSERT_TRUE(raw.error(CAN_ERR_CRTL, CAN_ERR_CRTL_ACTIVE));
  EXPECT_TRUE(reaches_state(*a_, BusState::kErrorActive));
  EXPECT_EQ(a_->counters().error_frames, 6U);
  EXPECT_EQ(a_->counters().error_passive_events, 1U);
  EXPECT_EQ(a_->counters().bus_off_events, 1U);

  // b saw the same error frames and the one data frame a sent after the restart, nothing else.
  Frame got;
  ASSERT_EQ(receive_within(*b_, got), PortStatus::kOk);
  EXPECT_EQ(got.id, 0x100U);
  EXPECT_TRUE(next_is_sentinel(*a_, *b_));
  EXPECT_EQ(b_->counters().error_frames, 6U);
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
  EXPECT_EQ(a_->counters().tx_bus_off, 1U);
  ASSERT_TRUE(raw.error(CAN_ERR_RESTARTED));
}

// A broken bus reports a bus error for every damaged frame. Before the fix those filled the
// error socket's queue (default size, bus errors in the mask) and the RESTARTED behind them was
// dropped, leaving the port bus-off for good. Now the flood is filtered out in the kernel.
TEST_F(SocketCan, BusErrorFloodCannotHideARestart) {
  const RawInjector raw;
  ASSERT_TRUE(raw.ok()) << std::strerror(errno);
  ASSERT_TRUE(raw.error(CAN_ERR_BUSOFF));
  ASSERT_TRUE(reaches_state(*a_, BusState::kBusOff));
  // a does not read during the flood, as a node stuck in a long cycle would not.
  constexpr int kFlood = 2000;
  const canid_t storm[] = {CAN_ERR_PROT | CAN_ERR_BUSERROR, CAN_ERR_ACK | CAN_ERR_BUSERROR, CAN_ERR_LOSTARB,
                           CAN_ERR_TX_TIMEOUT, CAN_ERR_TRX};
  for (int i = 0; i < kFlood; ++i) {
    for (const canid_t cls : storm) {
      ASSERT_TRUE(raw.error(cls)) << "flood frame " << i << ": " << std::strerror(errno);
    }
  }
  ASSERT_TRUE(raw.error(CAN_ERR_RESTARTED));
  EXPECT_TRUE(reaches_state(*a_, BusState::kErrorActive));
  EXPECT_EQ(a_->counters().error_frames, 2U) << "the flood reached the error socket";
  EXPECT_EQ(a_->send(make_frame(0x100U, 1U, kFlagNone)), PortStatus::kOk);
}

// More state frames than the error socket holds, while the port does not read: the kernel drops
// the excess; SO_RXQ_OVFL reports how many with the next frame queued, and they are counted in
// error_frames. (vcan has no IFLA_CAN_STATE to re-derive from; the slcan tests below cover that.)
TEST_F(SocketCan, ErrorSocketOverflowIsCounted) {
  const RawInjector raw;
  ASSERT_TRUE(raw.ok()) << std::strerror(errno);
  // Far more than the 2 MiB (1 MiB requested, doubled) error queue holds at ~770 bytes a frame
  // (measured: about 2700 fit).
  constexpr std::uint64_t kFlood = 12000U;
  const std::uint64_t softnet_before = softnet_dropped();
  for (std::uint64_t i = 0U; i < kFlood; ++i) {
    const std::uint8_t ctrl = ((i % 2U) == 0U) ? CAN_ERR_CRTL_TX_PASSIVE : CAN_ERR_CRTL_ACTIVE;
    ASSERT_TRUE(raw.error(CAN_ERR_CRTL, ctrl)) << "frame " << i << ": " << std::strerror(errno);
  }
  // Drain what was queued (at most 32 error frames per call), then one more frame carries the
  // drop count.
  Frame got;
  for (std::uint64_t i = 0U; i < (kFlood / 32U) + 10U; ++i) {
    ASSERT_NE(a_->receive(got), PortStatus::kOk);
  }
  ASSERT_TRUE(raw.error(CAN_ERR_BUSOFF));
  EXPECT_TRUE(reaches_state(*a_, BusState::kBusOff));
  const std::uint64_t softnet = softnet_dropped() - softnet_before;
  const PortCounters& c = a_->counters();
  std::printf(
      "[ err-ovfl ] injected %llu, error_frames %llu (received + lost), passive transitions seen %llu, "
      "softnet backlog drops %llu\n",
      static_cast<unsigned long long>(kFlood + 1U), static_cast<unsigned long long>(c.error_frames),
      static_cast<unsigned long long>(c.error_passive_events), static_cast<unsigned long long>(softnet));
  EXPECT_LT(c.error_passive_events, kFlood / 2U) << "nothing was dropped: the flood did not overflow the queue";
  EXPECT_GT(c.error_passive_events, 0U);
  EXPECT_LE(c.error_frames, kFlood + 1U);
  EXPECT_GE(c.error_frames + softnet, kFlood + 1U) << "error frames lost without being counted";
  EXPECT_EQ(c.bus_off_events, 1U);
  ASSERT_TRUE(raw.error(CAN_ERR_RESTARTED));
  EXPECT_TRUE(reaches_state(*a_, BusState::kErrorActive));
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
// A real can-dev interface: vcan has no controller and so no IFLA_CAN_STATE, but slcan (a serial
// line CAN adapter driver) is a can-dev device whose controller state follows what the "adapter"
// reports over its tty. Here the tty is a pty: the test plays the adapter, writing slcan state
// messages ("s" + a|w|p|b + 3-digit RX + 3-digit TX error counts) to the master side. That
// drives can_change_state()/can_bus_off() in the kernel, hence both the error frames and
// IFLA_CAN_STATE, so the port's netlink resync can be checked against what the kernel says.

class SlcanInterface {
 public:
  SlcanInterface() {
    // Non-blocking: a writer blocked on a full tty buffer is only woken by an N_TTY reader on
    // the other side, and slcan is not one, so a blocking write of more than the 64 KiB buffer
    // would sleep forever. adapter_says() retries instead.
    master_ = ::posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC | O_NONBLOCK);
    if ((master_ < 0) || (::grantpt(master_) != 0) || (::unlockpt(master_) != 0)) {
      const int err = errno;
      error_ = std::string("posix_openpt: ") + std::strerror(err) + " (is /dev/pts mounted?)";
      return;
    }
    char pts[64] = {};
    if (::ptsname_r(master_, pts, sizeof(pts)) != 0) {
      const int err = errno;
      error_ = std::string("ptsname_r: ") + std::strerror(err);
      return;
    }
    slave_ = ::open(pts, O_RDWR | O_NOCTTY | O_CLOEXEC);
    if (slave_ < 0) {
      const int err = errno;
      error_ = std::string("open ") + pts + ": " + std::strerror(err);
      return;
    }
    // slcan writes its commands ("O\r") and our frames to the adapter, i.e. to the master side,
    // and waits until they are consumed: something has to read them.
    reader_ = std::thread([this] { drain_master(); });
    const int ldisc = N_SLCAN;
    if (::ioctl(slave_, TIOCSETD, &ldisc) != 0) {
      const int err = errno;
      error_ = std::string("TIOCSETD N_SLCAN: ") + std::strerror(err) + " (is the slcan module loaded?)";
      return;
    }
    char name[IFNAMSIZ] = {};
    if (::ioctl(slave_, SIOCGIFNAME, name) != 0) {
      const int err = errno;
      error_ = std::string("SIOCGIFNAME on the slcan tty: ") + std::strerror(err);
      return;
    }
    name_ = name;
    if (!set_up(true)) {
      return;
    }
    ok_ = true;
  }

  ~SlcanInterface() {
    stop_.store(true);
    if (reader_.joinable()) {
      reader_.join();
    }
    // Closing the tty detaches the line discipline, which unregisters the interface.
    if (slave_ >= 0) {
      static_cast<void>(::close(slave_));
    }
    if (master_ >= 0) {
      static_cast<void>(::close(master_));
    }
  }
  SlcanInterface(const SlcanInterface&) = delete;
  SlcanInterface& operator=(const SlcanInterface&) = delete;

  [[nodiscard]] bool ok() const { return ok_; }
  [[nodiscard]] const std::string& error() const { return error_; }
  [[nodiscard]] const std::string& name() const { return name_; }

  // Brings the interface up or down (SIOCSIFFLAGS), as `ip link set <if> up|down` would.
  [[nodiscard]] bool set_up(bool up) {
    const int s = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (s < 0) {
      const int err = errno;
      error_ = std::string("socket: ") + std::strerror(err);
      return false;
    }
    ifreq ifr{};
    std::memcpy(ifr.ifr_name, name_.c_str(), name_.size());
    bool done = ::ioctl(s, SIOCGIFFLAGS, &ifr) == 0;
    if (done) {
      const auto flags = static_cast<unsigned int>(static_cast<unsigned short>(ifr.ifr_flags));
      ifr.ifr_flags = static_cast<short>(up ? (flags | IFF_UP) : (flags & ~static_cast<unsigned int>(IFF_UP)));
      done = ::ioctl(s, SIOCSIFFLAGS, &ifr) == 0;
    }
    if (!done) {
      const int err = errno;
      error_ = "SIOCSIFFLAGS " + name_ + ": " + std::strerror(err);
    }
    static_cast<void>(::close(s));
    return done;
  }

  // The adapter reports a controller state: 'a'ctive, 'w'arning, 'p'assive or 'b'us-off.
  [[nodiscard]] bool report_state(char state) const { return adapter_says(state_message(state)); }
  // Many state reports in one write (the flood test): one syscall instead of thousands.
  [[nodiscard]] bool report_states(const std::string& states) const {
    std::string text;
    for (const char state : states) {
      text += state_message(state);
      text += "\r";
    }
    return adapter_writes(text);
  }
  // The adapter received data frame 0x<id> with one byte.
  [[nodiscard]] bool report_frame(std::uint32_t id) const {
    char text[16] = {};
    static_cast<void>(std::snprintf(text, sizeof(text), "t%03X1AA", static_cast<unsigned int>(id)));
    return adapter_says(text);
  }

 private:
  [[nodiscard]] bool adapter_says(const std::string& message) const { return adapter_writes(message + "\r"); }

  // Writes `text` to the adapter side, waiting for slcan to consume a full tty buffer.
  [[nodiscard]] bool adapter_writes(const std::string& text) const {
    const auto deadline = steady_clock::now() + (4 * kTimeout);
    std::size_t done = 0U;
    while (done < text.size()) {
      const ssize_t n = ::write(master_, text.data() + done, text.size() - done);
      if (n >= 0) {
        done += static_cast<std::size_t>(n);
        continue;
      }
      const int err = errno;
      if ((err != EAGAIN) && (err != EINTR)) {
        return false;
      }
      if (steady_clock::now() >= deadline) {
        return false;
      }
      std::this_thread::sleep_for(milliseconds(1));
    }
    return true;
  }

  static std::string state_message(char state) {
    const char* counts = (state == 'b') ? "256256" : (state == 'p') ? "150150" : (state == 'w') ? "100100" : "000000";
    return std::string("s") + state + counts;
  }

  void drain_master() {
    char sink[256];
    while (!stop_.load()) {
      pollfd p{};
      p.fd = master_;
      p.events = POLLIN;
      if ((::poll(&p, 1, 20) > 0) && ((p.revents & POLLIN) != 0)) {
        static_cast<void>(::read(master_, sink, sizeof(sink)));  // content is irrelevant
      }
    }
  }

  int master_{-1};
  int slave_{-1};
  std::string name_;
  std::string error_;
  bool ok_{false};
  std::atomic<bool> stop_{false};
  std::thread reader_;
};

// Drains p until it has seen data frame `id` (which the adapter reported after everything else),
// so all the adapter's earlier reports have reached p's sockets or been dropped there.
::testing::AssertionResult saw_frame(CanPort& p, std::uint32_t id) {
  const auto deadline = steady_clock::now() + kTimeout;
  while (steady_clock::now() < deadline) {
    Frame f;
    if ((p.receive(f) == PortStatus::kOk) && (f.id == id)) {
      return ::testing::AssertionSuccess();
    }
    std::this_thread::sleep_for(milliseconds(1));
  }
  return ::testing::AssertionFailure() << "frame 0x" << std::hex << id << " never arrived";
}

class SocketCanController : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(slcan_.ok()) << slcan_.error() << "\n" << kHowToRun; }
  SlcanInterface slcan_;
};

// A port opened while the controller is already error-passive says so at once: the state comes
// from IFLA_CAN_STATE, not from an error frame it could not have seen.
TEST_F(SocketCanController, OpenReadsTheControllerStateFromNetlink) {
  std::unique_ptr<CanPort> witness = open_ok(slcan_.name().c_str());
  ASSERT_NE(witness, nullptr);
  EXPECT_EQ(witness->bus_state(), BusState::kErrorActive);
  ASSERT_TRUE(slcan_.report_state('p'));
  ASSERT_TRUE(reaches_state(*witness, BusState::kErrorPassive));  // the kernel has moved
  std::unique_ptr<CanPort> late = open_ok(slcan_.name().c_str());
  ASSERT_NE(late, nullptr);
  EXPECT_EQ(late->bus_state(), BusState::kErrorPassive);
  EXPECT_EQ(late->counters().error_frames, 0U);
}

// The port sleeps through more state changes than its error queue holds, and the last one (back
// to active) is dropped. Decoding what was queued would leave it at the last toggle it read;
// the resync after the queue ran empty gets the controller's real state.
TEST_F(SocketCanController, StateLostInAFullErrorQueueIsReadBackFromNetlink) {
  std::unique_ptr<CanPort> p = open_ok(slcan_.name().c_str());
  std::unique_ptr<CanPort> witness = open_ok(slcan_.name().c_str());
  ASSERT_TRUE(p && witness);
  constexpr int kToggles = 8000;  // ~3x what the 2 MiB error queue holds
  std::string toggles;
  for (int i = 0; i < kToggles; ++i) {
    toggles += ((i % 2) == 0) ? 'p' : 'w';
  }
  ASSERT_TRUE(slcan_.report_states(toggles)) << std::strerror(errno);
  ASSERT_TRUE(slcan_.report_state('a'));
  ASSERT_TRUE(slcan_.report_frame(0x123U));
  ASSERT_TRUE(saw_frame(*witness, 0x123U));
  ASSERT_TRUE(saw_frame(*p, 0x123U));
  Frame f;
  for (int i = 0; i < (kToggles / 32) + 10; ++i) {
    static_cast<void>(p->receive(f));
  }
  const PortCounters& c = p->counters();
  std::printf("[ resync   ] %d state reports, port read %llu error frames, %llu passive transitions\n", kToggles + 1,
              static_cast<unsigned long long>(c.error_frames), static_cast<unsigned long long>(c.error_passive_events));
  EXPECT_LT(c.error_frames, static_cast<std::uint64_t>(kToggles)) << "the queue did not overflow";
  EXPECT_EQ(p->bus_state(), BusState::kErrorActive);
}

// Bus-off, then the controller becomes active again without any error frame (here: the interface
// is taken down, which stops the controller, and up, which starts it error-active). Only the
// periodic resync while bus-off can notice, and it must, within a few resync periods.
TEST_F(SocketCanController, RecoveryWithoutAnErrorFrameIsNoticedWhileBusOff) {
  std::unique_ptr<CanPort> p = open_ok(slcan_.name().c_str());
  ASSERT_NE(p, nullptr);
  ASSERT_TRUE(slcan_.report_state('b'));
  ASSERT_TRUE(reaches_state(*p, BusState::kBusOff));
  EXPECT_EQ(p->send(make_frame(0x100U, 1U, kFlagNone)), PortStatus::kBusOff);
  ASSERT_TRUE(slcan_.set_up(false)) << slcan_.error();
  // While down: each socket reports ENETDOWN once (an I/O error, and a reason to resync), and
  // the controller is STOPPED, which is no bus state: the port stays bus-off. Reading until both
  // errors are consumed leaves nothing but the timer to trigger the next resync.
  Frame f;
  int calls = 0;
  for (; (calls < 100) && (p->counters().io_errors < 2U); ++calls) {
    static_cast<void>(p->receive(f));
  }
  EXPECT_EQ(p->counters().io_errors, 2U) << "after " << calls << " receive() calls";
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(p->receive(f), PortStatus::kWouldBlock);
    std::this_thread::sleep_for(milliseconds(25));  // more than a resync period each
  }
  EXPECT_EQ(p->bus_state(), BusState::kBusOff) << "a stopped controller was taken for a working one";
  ASSERT_TRUE(slcan_.set_up(true)) << slcan_.error();
  const std::uint64_t frames_before = p->counters().error_frames;
  const std::uint64_t io_before = p->counters().io_errors;
  EXPECT_TRUE(reaches_state(*p, BusState::kErrorActive));
  EXPECT_EQ(p->counters().error_frames, frames_before) << "an error frame reported the recovery after all";
  EXPECT_EQ(p->counters().io_errors, io_before) << "an I/O error, not the timer, triggered the resync";
  EXPECT_EQ(p->counters().bus_off_events, 1U);
  EXPECT_EQ(p->send(make_frame(0x100U, 1U, kFlagNone)), PortStatus::kOk);
}

// ---------------------------------------------------------------------------------------------
// Interop with can-utils (the VM script always puts them in the image): our frames must look to
// the standard tools exactly as theirs look to us.

bool have_can_utils() {
  return (::access("/usr/bin/cansend", X_OK) == 0) && (::access("/usr/bin/candump", X_OK) == 0);
}

TEST_F(SocketCan, CansendFramesArriveIntact) {
  ASSERT_TRUE(have_can_utils()) << "/usr/bin/cansend or candump missing: " << kHowToRun;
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
  ASSERT_TRUE(have_can_utils()) << "/usr/bin/cansend or candump missing: " << kHowToRun;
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
