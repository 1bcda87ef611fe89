// SPDX-License-Identifier: Apache-2.0
// SocketCAN backend: a CanPort on a Linux CAN interface (can0, vcan0, ...) through AF_CAN raw
// sockets. Two sockets per port: one carries data frames, the other only error frames, so that
// bus-off is noticed by a node that only sends and never calls receive().
//
// Opening allocates (the port object, its name); send() and receive() only use the stack.

#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <net/if_arp.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <string_view>
#include <utility>

#include "can/can_backends.hpp"

namespace cdli::can {
namespace {

// The fallback named in the "no CAN in this kernel" message: the UDP bus keeps SocketCAN frame
// semantics, so a developer on such a machine can still run the stack.
constexpr const char* kUdpFallback = "udp:239.255.0.1:47000";

// Error classes worth decoding or counting. CAN_ERR_BUSERROR may flood on a broken bus; it is
// included because it is only counted, and receive()/send() drain a bounded number per call.
constexpr can_err_mask_t kErrorMask = CAN_ERR_TX_TIMEOUT | CAN_ERR_LOSTARB | CAN_ERR_CRTL | CAN_ERR_PROT | CAN_ERR_TRX |
                                      CAN_ERR_ACK | CAN_ERR_BUSOFF | CAN_ERR_BUSERROR | CAN_ERR_RESTARTED;

// Bounds the work one call may do, so an error storm or a burst of malformed frames cannot
// stretch a control cycle; whatever is left is picked up by the next call.
constexpr int kMaxErrorFramesPerPoll = 16;
constexpr int kMaxSkippedFramesPerReceive = 32;

constexpr std::size_t kClassicMtu = CAN_MTU;
constexpr std::size_t kFdMtu = CANFD_MTU;

// Owns a descriptor during open(), so every early return closes what was opened so far.
class UniqueFd {
 public:
  explicit UniqueFd(int fd) : fd_(fd) {}
  ~UniqueFd() {
    if (fd_ >= 0) {
      // Nothing useful can be done about a failed close() here; Linux frees the descriptor anyway.
      static_cast<void>(::close(fd_));
    }
  }
  UniqueFd(const UniqueFd&) = delete;
  UniqueFd& operator=(const UniqueFd&) = delete;
  UniqueFd(UniqueFd&&) = delete;
  UniqueFd& operator=(UniqueFd&&) = delete;

  [[nodiscard]] int get() const { return fd_; }
  [[nodiscard]] int release() { return std::exchange(fd_, -1); }

 private:
  int fd_;
};

std::string errno_text(int err) {
  return std::string(std::strerror(err));
}

OpenResult fail(std::string message) {
  OpenResult r;
  r.error = std::move(message);
  return r;
}

std::string not_found_message(const std::string& ifname) {
  return "socketcan: interface '" + ifname + "' not found: bring it up with `ip link set " + ifname +
         " up type can bitrate 1000000 dbitrate 5000000 fd on` or for tests `ip link add dev " + ifname +
         " type vcan && ip link set " + ifname + " mtu 72 up`";
}

template <typename T>
bool set_option(int fd, int level, int name, const T& value) {
  return ::setsockopt(fd, level, name, &value, static_cast<socklen_t>(sizeof(value))) == 0;
}

class SocketCanPort final : public CanPort {
 public:
  SocketCanPort(int data_fd, int err_fd, bool fd_capable, std::string port_name)
      : data_fd_(data_fd), err_fd_(err_fd), fd_capable_(fd_capable), name_(std::move(port_name)) {}

  ~SocketCanPort() override {
    // As in UniqueFd: a failed close() cannot be acted upon in a destructor.
    static_cast<void>(::close(data_fd_));
    static_cast<void>(::close(err_fd_));
  }

  SocketCanPort(const SocketCanPort&) = delete;
  SocketCanPort& operator=(const SocketCanPort&) = delete;
  SocketCanPort(SocketCanPort&&) = delete;
  SocketCanPort& operator=(SocketCanPort&&) = delete;

  [[nodiscard]] PortStatus send(const Frame& frame) override {
    // Errors first: a bus-off reported since the last call must refuse this very frame.
    poll_errors();
    if (!is_valid_frame(frame)) {
      ++counters_.tx_invalid;
      return PortStatus::kInvalidFrame;
    }
    if (frame.is_fd() && !fd_capable_) {
      // A classic-only interface (MTU 16) cannot carry FD frames; the kernel would answer EINVAL,
      // which would look like an I/O fault rather than what it is: a frame this bus cannot carry.
      ++counters_.tx_invalid;
      return PortStatus::kInvalidFrame;
    }
    if (state_ == BusState::kBusOff) {
      return PortStatus::kBusOff;
    }

    ssize_t written = 0;
    std::size_t size = 0U;
    if (frame.is_fd()) {
      canfd_frame cfd{};
      cfd.can_id = frame.id;
      cfd.len = frame.len;
      // CANFD_FDF is left to the kernel (kernels that know it set it themselves): the frame
      // size already says "FD".
      std::uint8_t flags = 0U;
      if (frame.brs()) {
        flags = static_cast<std::uint8_t>(flags | CANFD_BRS);
      }
      if ((frame.flags & kFlagEsi) != 0U) {
        flags = static_cast<std::uint8_t>(flags | CANFD_ESI);
      }
      cfd.flags = flags;
      std::memcpy(cfd.data, frame.data, frame.len);
      size = kFdMtu;
      written = ::write(data_fd_, &cfd, size);
    } else {
      can_frame cf{};
      cf.can_id = frame.id;
      cf.len = frame.len;
      std::memcpy(cf.data, frame.data, frame.len);
      size = kClassicMtu;
      written = ::write(data_fd_, &cf, size);
    }

    if (written < 0) {
      const int err = errno;
      // ENOBUFS is what a full device queue gives on a CAN socket (EAGAIN on a full socket
      // buffer); EINTR likewise means "not sent, try again". None of them is a fault.
      if ((err == ENOBUFS) || (err == EAGAIN) || (err == EWOULDBLOCK) || (err == EINTR)) {
        ++counters_.tx_would_block;
        return PortStatus::kWouldBlock;
      }
      ++counters_.io_errors;
      return PortStatus::kIoError;
    }
    if (static_cast<std::size_t>(written) != size) {
      // A raw CAN socket writes whole frames or nothing; a short write means something is badly off.
      ++counters_.io_errors;
      return PortStatus::kIoError;
    }
    ++counters_.tx_frames;
    return PortStatus::kOk;
  }

  [[nodiscard]] PortStatus receive(Frame& frame) override {
    poll_errors();
    for (int skipped = 0; skipped < kMaxSkippedFramesPerReceive; ++skipped) {
      canfd_frame cfd{};
      iovec iov{};
      iov.iov_base = &cfd;
      iov.iov_len = sizeof(cfd);
      // Room for the SO_RXQ_OVFL drop counter, the only ancillary data this socket asks for.
      alignas(cmsghdr) unsigned char control[CMSG_SPACE(sizeof(std::uint32_t))];
      msghdr msg{};
      msg.msg_iov = &iov;
      msg.msg_iovlen = 1U;
      msg.msg_control = control;
      msg.msg_controllen = sizeof(control);

      const ssize_t n = ::recvmsg(data_fd_, &msg, MSG_DONTWAIT);
      if (n < 0) {
        const int err = errno;
        if ((err == EAGAIN) || (err == EWOULDBLOCK)) {
          return PortStatus::kWouldBlock;
        }
        if (err == EINTR) {
          continue;
        }
        ++counters_.io_errors;
        return PortStatus::kIoError;
      }
      account_drops(msg);

      const auto size = static_cast<std::size_t>(n);
      const bool fd = (size == kFdMtu);
      if (((msg.msg_flags & MSG_TRUNC) != 0) || (!fd && (size != kClassicMtu))) {
        // Neither a classic nor an FD frame (e.g. CAN XL, which this socket never enabled).
        ++counters_.rx_invalid;
        continue;
      }
      if ((cfd.can_id & CAN_ERR_FLAG) != 0U) {
        // The data socket has an empty error mask, but decoding is harmless and keeps the
        // "error frames are never data" promise even if that ever changes.
        apply_error_frame(cfd.can_id, cfd.data);
        continue;
      }
      if ((cfd.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG)) != 0U) {
        // The protocol uses 11-bit data frames only; extended or remote frames are foreign.
        ++counters_.rx_invalid;
        continue;
      }
      if (fd ? !is_valid_fd_len(cfd.len) : (cfd.len > kMaxClassicLen)) {
        // vcan passes FD lengths between the DLC steps (e.g. 13) straight through.
        ++counters_.rx_invalid;
        continue;
      }
      const std::uint32_t id = cfd.can_id & CAN_SFF_MASK;
      if (!filters_accept(filters_, filter_count_, id)) {
        // Queued before the last set_filters(): the kernel filtered with the old set.
        ++counters_.rx_filtered;
        continue;
      }

      frame.id = id;
      frame.len = cfd.len;
      std::uint8_t flags = kFlagNone;
      if (fd) {
        // A classic frame's byte 5 is padding, so flags are read from FD frames only.
        flags = static_cast<std::uint8_t>(flags | kFlagFd);
        if ((cfd.flags & CANFD_BRS) != 0U) {
          flags = static_cast<std::uint8_t>(flags | kFlagBrs);
        }
        if ((cfd.flags & CANFD_ESI) != 0U) {
          flags = static_cast<std::uint8_t>(flags | kFlagEsi);
        }
      }
      frame.flags = flags;
      std::memcpy(frame.data, cfd.data, cfd.len);
      // No stale bytes from whatever the caller's frame held before.
      std::memset(frame.data + cfd.len, 0, sizeof(frame.data) - cfd.len);
      ++counters_.rx_frames;
      return PortStatus::kOk;
    }
    return PortStatus::kWouldBlock;
  }

  [[nodiscard]] PortStatus set_filters(const Filter* filters, std::size_t n) override {
    if (n > kMaxFilters) {
      return PortStatus::kTooManyFilters;
    }
    if ((n > 0U) && (filters == nullptr)) {
      // No better-fitting status exists in PortStatus for a bad argument.
      return PortStatus::kInvalidFrame;
    }
    can_filter kernel[kMaxFilters]{};
    std::size_t k = 0U;
    if (n == 0U) {
      // An empty CAN_RAW_FILTER list would mean "receive nothing"; accept-all is one {0, 0} filter.
      // It also lets extended/remote frames through, so they get counted as rx_invalid.
      kernel[0] = can_filter{0U, 0U};
      k = 1U;
    } else {
      for (std::size_t i = 0U; i < n; ++i) {
        const Filter& f = filters[i];
        if (((f.id & f.mask) & ~kMaxStdId) != 0U) {
          // Demands an ID bit above bit 10: no 11-bit frame can match, exactly as in
          // filters_accept(). Truncating it instead would turn it into an accept-all.
          continue;
        }
        // The EFF and RTR bits in the mask keep extended and remote frames out in the kernel;
        // bit 29 (CAN_INV_FILTER) is never set in can_id, so no filter is accidentally inverted.
        kernel[k].can_id = f.id & CAN_SFF_MASK;
        kernel[k].can_mask = (f.mask & CAN_SFF_MASK) | CAN_EFF_FLAG | CAN_RTR_FLAG;
        ++k;
      }
    }
    // k may be 0 here: every filter was unmatchable, and "receive nothing" is then the answer.
    const auto len = static_cast<socklen_t>(k * sizeof(can_filter));
    if (::setsockopt(data_fd_, SOL_CAN_RAW, CAN_RAW_FILTER, kernel, len) != 0) {
      ++counters_.io_errors;
      return PortStatus::kIoError;
    }
    // Kept to drop frames already queued under the previous filter set (see receive()).
    for (std::size_t i = 0U; i < n; ++i) {
      filters_[i] = filters[i];
    }
    filter_count_ = n;
    return PortStatus::kOk;
  }

  [[nodiscard]] BusState bus_state() const override { return state_; }
  [[nodiscard]] const PortCounters& counters() const override { return counters_; }
  [[nodiscard]] const char* name() const override { return name_.c_str(); }

 private:
  void poll_errors() {
    for (int i = 0; i < kMaxErrorFramesPerPoll; ++i) {
      can_frame cf{};
      const ssize_t n = ::recv(err_fd_, &cf, sizeof(cf), MSG_DONTWAIT);
      if (n < 0) {
        const int err = errno;
        if (err == EINTR) {
          continue;
        }
        if ((err != EAGAIN) && (err != EWOULDBLOCK)) {
          ++counters_.io_errors;
        }
        return;
      }
      // Error frames are always classic frames with CAN_ERR_FLAG; the socket has no data filter,
      // so anything else would be a kernel surprise and is ignored.
      if ((static_cast<std::size_t>(n) == kClassicMtu) && ((cf.can_id & CAN_ERR_FLAG) != 0U)) {
        apply_error_frame(cf.can_id, cf.data);
      }
    }
  }

  // Decodes one error frame (linux/can/error.h) into the bus state and the counters.
  void apply_error_frame(canid_t can_id, const std::uint8_t* data) {
    ++counters_.error_frames;
    const canid_t cls = can_id & CAN_ERR_MASK;
    // Applied from least to most severe, so a frame carrying several classes ends in the worst.
    if ((cls & CAN_ERR_RESTARTED) != 0U) {
      enter(BusState::kErrorActive);
    }
    if ((cls & CAN_ERR_CRTL) != 0U) {
      const std::uint8_t ctrl = data[1];
      if ((ctrl & CAN_ERR_CRTL_RX_OVERFLOW) != 0U) {
        // The controller lost at least one frame; how many is not reported.
        ++counters_.rx_overflow;
      }
      // The kernel reports the state it moved to, downwards as well (passive -> warning ->
      // active), so the frame's state replaces ours rather than ratcheting it up.
      if ((ctrl & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) != 0U) {
        enter(BusState::kErrorPassive);
      } else if ((ctrl & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING)) != 0U) {
        enter(BusState::kErrorWarning);
      } else if ((ctrl & CAN_ERR_CRTL_ACTIVE) != 0U) {
        enter(BusState::kErrorActive);
      }
    }
    if ((cls & CAN_ERR_BUSOFF) != 0U) {
      enter(BusState::kBusOff);
    }
  }

  void enter(BusState next) {
    if (next == state_) {
      return;  // events count transitions, not repeated reports of the same state
    }
    if (next == BusState::kBusOff) {
      ++counters_.bus_off_events;
    } else if (next == BusState::kErrorPassive) {
      ++counters_.error_passive_events;
    }
    state_ = next;
  }

  // SO_RXQ_OVFL attaches the socket's cumulative drop count to each frame queued after a drop;
  // the difference to the last value is what this port lost to a full receive queue.
  void account_drops(msghdr& msg) {
    for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
      if ((c->cmsg_level == SOL_SOCKET) && (c->cmsg_type == SO_RXQ_OVFL) &&
          (c->cmsg_len >= CMSG_LEN(sizeof(std::uint32_t)))) {
        std::uint32_t total = 0U;
        std::memcpy(&total, CMSG_DATA(c), sizeof(total));
        // Unsigned subtraction stays right across the counter's wrap-around.
        counters_.rx_overflow += static_cast<std::uint32_t>(total - last_drop_total_);
        last_drop_total_ = total;
      }
    }
  }

  int data_fd_;
  int err_fd_;
  bool fd_capable_;
  std::string name_;
  BusState state_{BusState::kErrorActive};
  PortCounters counters_{};
  Filter filters_[kMaxFilters]{};
  std::size_t filter_count_{0U};
  std::uint32_t last_drop_total_{0U};
};

// Opens, configures and binds one raw socket; on failure fills *error and returns -1.
int open_raw_socket(const std::string& ifname, std::string* error) {
  const int s = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (s >= 0) {
    return s;
  }
  const int err = errno;
  if (err == EAFNOSUPPORT) {
    *error = "socketcan: cannot open '" + ifname + "': this kernel has no CAN support (socket(AF_CAN) failed: " + errno_text(err) +
             "): load it with `modprobe can can-raw` (and `modprobe vcan` for a virtual bus), or use " + kUdpFallback +
             " instead";
  } else if (err == EPROTONOSUPPORT) {
    *error = "socketcan: cannot open '" + ifname + "': the kernel has AF_CAN but no raw CAN protocol (" + errno_text(err) +
             "): load it with `modprobe can-raw`, or use " + kUdpFallback + " instead";
  } else {
    *error = "socketcan: socket(AF_CAN, SOCK_RAW, CAN_RAW) for '" + ifname + "' failed: " + errno_text(err);
  }
  return -1;
}

bool bind_to(int fd, int ifindex) {
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifindex;
  return ::bind(fd, reinterpret_cast<const sockaddr*>(&addr), static_cast<socklen_t>(sizeof(addr))) == 0;
}

}  // namespace

OpenResult open_socketcan(std::string_view ifname) {
  const std::string name(ifname);
  if (name.empty() || (name.size() >= IFNAMSIZ) || (name.find('\0') != std::string::npos) ||
      (name.find('/') != std::string::npos)) {
    return fail("socketcan: invalid interface name '" + name + "': expected 1.." + std::to_string(IFNAMSIZ - 1) +
                " characters such as can0 or vcan0");
  }

  std::string error;
  UniqueFd data(open_raw_socket(name, &error));
  if (data.get() < 0) {
    return fail(error);
  }

  const unsigned int index = ::if_nametoindex(name.c_str());
  if (index == 0U) {
    return fail(not_found_message(name));
  }

  ifreq ifr{};
  std::memcpy(ifr.ifr_name, name.data(), name.size());  // fits: checked against IFNAMSIZ above
  if (::ioctl(data.get(), SIOCGIFHWADDR, &ifr) != 0) {
    return fail("socketcan: cannot read the link type of '" + name + "': " + errno_text(errno));
  }
  if (ifr.ifr_hwaddr.sa_family != ARPHRD_CAN) {
    return fail("socketcan: '" + name + "' is not a CAN interface (link type " +
                std::to_string(ifr.ifr_hwaddr.sa_family) + "): use a CAN interface such as can0 or vcan0");
  }
  if (::ioctl(data.get(), SIOCGIFFLAGS, &ifr) != 0) {
    return fail("socketcan: cannot read the flags of '" + name + "': " + errno_text(errno));
  }
  if ((static_cast<unsigned int>(ifr.ifr_flags) & IFF_UP) == 0U) {
    // Binding would succeed, but every send would fail with ENETDOWN: say so now, with the fix.
    return fail("socketcan: interface '" + name + "' is down: bring it up with `ip link set " + name +
                " up type can bitrate 1000000 dbitrate 5000000 fd on` (or `ip link set " + name + " up` for vcan)");
  }
  if (::ioctl(data.get(), SIOCGIFMTU, &ifr) != 0) {
    return fail("socketcan: cannot read the MTU of '" + name + "': " + errno_text(errno));
  }
  const int mtu = ifr.ifr_mtu;
  if (mtu < static_cast<int>(kClassicMtu)) {
    return fail("socketcan: '" + name + "' has MTU " + std::to_string(mtu) + ", smaller than a CAN frame");
  }
  // MTU 16 is a classic-only controller; 72 (or more, for CAN XL) carries FD frames.
  const bool fd_capable = mtu >= static_cast<int>(kFdMtu);

  // Stated explicitly rather than relied upon as defaults, since they are part of the port's
  // contract: other local ports see our frames, we never see our own.
  const int on = 1;
  const int off = 0;
  const can_err_mask_t no_errors = 0U;
  const can_filter accept_all{0U, 0U};
  if (!set_option(data.get(), SOL_CAN_RAW, CAN_RAW_FD_FRAMES, on) ||
      !set_option(data.get(), SOL_CAN_RAW, CAN_RAW_LOOPBACK, on) ||
      !set_option(data.get(), SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, off) ||
      !set_option(data.get(), SOL_CAN_RAW, CAN_RAW_ERR_FILTER, no_errors) ||
      !set_option(data.get(), SOL_CAN_RAW, CAN_RAW_FILTER, accept_all) ||
      !set_option(data.get(), SOL_SOCKET, SO_RXQ_OVFL, on)) {
    return fail("socketcan: configuring the data socket for '" + name + "' failed: " + errno_text(errno));
  }
  if (!bind_to(data.get(), static_cast<int>(index))) {
    const int err = errno;
    if (err == ENODEV) {
      return fail(not_found_message(name));  // removed between the look-up and the bind
    }
    return fail("socketcan: bind to '" + name + "' failed: " + errno_text(err));
  }

  UniqueFd errors(open_raw_socket(name, &error));
  if (errors.get() < 0) {
    return fail(error);
  }
  // An empty CAN_RAW_FILTER list receives no data frames: this socket sees error frames only.
  if ((::setsockopt(errors.get(), SOL_CAN_RAW, CAN_RAW_FILTER, nullptr, 0) != 0) ||
      !set_option(errors.get(), SOL_CAN_RAW, CAN_RAW_ERR_FILTER, kErrorMask)) {
    return fail("socketcan: configuring the error socket for '" + name + "' failed: " + errno_text(errno));
  }
  if (!bind_to(errors.get(), static_cast<int>(index))) {
    return fail("socketcan: bind of the error socket to '" + name + "' failed: " + errno_text(errno));
  }

  OpenResult r;
  r.port = std::make_unique<SocketCanPort>(data.get(), errors.get(), fd_capable, "socketcan:" + name);
  // Ownership moves only once the port exists, so a failed allocation still closes both.
  static_cast<void>(data.release());
  static_cast<void>(errors.release());
  return r;
}

}  // namespace cdli::can
