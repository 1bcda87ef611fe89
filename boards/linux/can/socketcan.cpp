// SPDX-License-Identifier: Apache-2.0
// SocketCAN backend: a CanPort on a Linux CAN interface (can0, vcan0, ...) through AF_CAN raw
// sockets. Two sockets per port: one carries data frames, the other only error frames, so that
// bus-off is noticed by a node that only sends and never calls receive().
//
// Bus state: error frames are the event stream; rtnetlink's IFLA_CAN_STATE is the truth it is
// checked against whenever events may have been missed (see resync_state()). vcan has no
// controller and so no IFLA_CAN_STATE: there, error frames are the only source, which is fine
// because they are also the only way its "state" can change.
//
// Opening allocates (the port object, its name, the netlink reply buffer); send() and receive()
// only use the stack, that buffer and the port's receive batch: receive() takes up to 16
// frames per syscall (recvmmsg) and hands them out one per call, and polls the error socket
// once per batch rather than once per frame (a bridge draining 4-8 frames a cycle per bus made
// two syscalls for each).

#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/netlink.h>
#include <linux/can/raw.h>
#include <linux/if_link.h>
#include <linux/netlink.h>
#include <linux/rtnetlink.h>
#include <net/if.h>
#include <net/if_arp.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <string_view>
#include <utility>

#include "can/can_backends.hpp"
#include "can/rx_batch.hpp"

namespace cdli::can {
namespace {

// The fallback named in the "no CAN in this kernel" message: the UDP bus keeps SocketCAN frame
// semantics, so a developer on such a machine can still run the stack.
constexpr const char* kUdpFallback = "udp:239.255.0.1:47000";

// Only the error classes that drive bus_state() or a counter: controller problems (warning,
// passive, active again, controller RX overflow), bus-off and restarted. The kernel delivers an
// error frame when it has any class in this mask, so a driver that reports a state change
// together with the bus error that caused it still gets through via CAN_ERR_CRTL.
// Left out on purpose: CAN_ERR_BUSERROR, CAN_ERR_PROT and CAN_ERR_ACK come once per damaged or
// unacknowledged frame, thousands per second on a broken bus (a lone node without a partner
// sees an ACK error on every attempt); they change no state, and in the queue they would push
// out the one BUSOFF or RESTARTED frame that matters. Lost arbitration, TX timeout and
// transceiver reports carry no state either.
constexpr can_err_mask_t kErrorMask = CAN_ERR_CRTL | CAN_ERR_BUSOFF | CAN_ERR_RESTARTED;

// The error socket's receive buffer request. State frames are rare (a few per state change),
// so the default ~200 frames would do for normal operation; the larger buffer covers a process
// that is stopped for a while on a flapping bus. Granted in full with CAP_NET_ADMIN, otherwise
// capped at net.core.rmem_max; either way losses are counted (SO_RXQ_OVFL) and trigger a resync.
constexpr int kErrorRcvBufRequest = 1024 * 1024;

// Bounds the work one call may do, so an error storm or a burst of malformed frames cannot
// stretch a control cycle; whatever is left is picked up by the next call.
constexpr int kMaxErrorFramesPerPoll = 32;
constexpr int kMaxSkippedFramesPerReceive = 32;

// While bus-off (or after a refused send that may hide a bus-off) the state is re-read from
// netlink at most this often, so a missed RESTARTED frame delays recovery by at most this much.
// Not every call: an RTM_GETLINK request takes the rtnl lock, which other processes may hold
// for milliseconds while they reconfigure interfaces.
constexpr std::int64_t kResyncPeriodNs = 20LL * 1000LL * 1000LL;

// RTM_GETLINK's reply for one CAN interface is 1..2 KiB; the buffer is allocated once at open.
constexpr std::size_t kNetlinkBufBytes = 8192U;

constexpr std::size_t kClassicMtu = CAN_MTU;
constexpr std::size_t kFdMtu = CANFD_MTU;

// Owns a descriptor during open(), so every early return closes what was opened so far.
class UniqueFd {
 public:
  explicit UniqueFd(int fd) : fd_(fd) {}
  ~UniqueFd() { reset(); }
  UniqueFd(const UniqueFd&) = delete;
  UniqueFd& operator=(const UniqueFd&) = delete;
  UniqueFd(UniqueFd&&) = delete;
  UniqueFd& operator=(UniqueFd&&) = delete;

  [[nodiscard]] int get() const { return fd_; }
  [[nodiscard]] int release() { return std::exchange(fd_, -1); }
  void reset() {
    if (fd_ >= 0) {
      // Nothing useful can be done about a failed close() here; Linux frees the descriptor anyway.
      static_cast<void>(::close(std::exchange(fd_, -1)));
    }
  }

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

// CLOCK_MONOTONIC in ns; 0 if the clock cannot be read (then every rate limit below simply
// lets the next check through, which is safe).
std::int64_t now_ns() {
  timespec t{};
  if (::clock_gettime(CLOCK_MONOTONIC, &t) != 0) {
    return 0;
  }
  return (static_cast<std::int64_t>(t.tv_sec) * 1000000000LL) + static_cast<std::int64_t>(t.tv_nsec);
}

// --- rtnetlink: IFLA_CAN_STATE -----------------------------------------------------------------
// Parsed by hand rather than with the NLMSG_*/RTA_* macros: they mix signed and unsigned
// arithmetic (which -Wconversion -Werror rejects) and assume aligned buffers; here every header
// is memcpy'd out and every length is checked against what is left.

enum class LinkQuery : std::uint8_t {
  kState,       // *can_state holds the interface's IFLA_CAN_STATE
  kNoCanState,  // answered, but without IFLA_CAN_STATE (vcan, vxcan: no controller)
  kUnanswered,  // no usable answer this time (send/recv failed, error reply, truncated)
};

constexpr std::size_t align4(std::size_t n) {
  return (n + 3U) & ~static_cast<std::size_t>(3U);
}

// Finds attribute `type` among the rtattrs in [p, p + len); on success *out/*out_len is its payload.
bool find_attr(const unsigned char* p, std::size_t len, std::uint16_t type, const unsigned char** out,
               std::size_t* out_len) {
  std::size_t off = 0U;
  while ((len - off) >= sizeof(rtattr)) {
    rtattr a{};
    std::memcpy(&a, p + off, sizeof(a));
    if ((a.rta_len < sizeof(rtattr)) || (a.rta_len > (len - off))) {
      return false;  // malformed: stop rather than read past the message
    }
    // NLA_F_NESTED / NLA_F_NET_BYTEORDER may be set on the type; they are not part of it.
    if ((a.rta_type & NLA_TYPE_MASK) == type) {
      *out = p + off + align4(sizeof(rtattr));
      *out_len = a.rta_len - align4(sizeof(rtattr));
      return true;
    }
    const std::size_t step = align4(a.rta_len);
    if (step >= (len - off)) {
      return false;
    }
    off += step;
  }
  return false;
}

// Extracts IFLA_LINKINFO / IFLA_INFO_DATA / IFLA_CAN_STATE from one RTM_NEWLINK payload.
LinkQuery parse_link(const unsigned char* p, std::size_t len, int ifindex, std::uint32_t* can_state) {
  if (len < align4(sizeof(ifinfomsg))) {
    return LinkQuery::kUnanswered;
  }
  ifinfomsg ifi{};
  std::memcpy(&ifi, p, sizeof(ifi));
  if (ifi.ifi_index != ifindex) {
    return LinkQuery::kUnanswered;
  }
  const unsigned char* attrs = p + align4(sizeof(ifinfomsg));
  const std::size_t attrs_len = len - align4(sizeof(ifinfomsg));
  const unsigned char* info = nullptr;
  std::size_t info_len = 0U;
  const unsigned char* data = nullptr;
  std::size_t data_len = 0U;
  const unsigned char* state = nullptr;
  std::size_t state_len = 0U;
  if (!find_attr(attrs, attrs_len, IFLA_LINKINFO, &info, &info_len) ||
      !find_attr(info, info_len, IFLA_INFO_DATA, &data, &data_len) ||
      !find_attr(data, data_len, IFLA_CAN_STATE, &state, &state_len) || (state_len < sizeof(std::uint32_t))) {
    return LinkQuery::kNoCanState;
  }
  std::memcpy(can_state, state, sizeof(std::uint32_t));
  return LinkQuery::kState;
}

// One RTM_GETLINK round trip. rtnetlink handles a request synchronously inside send(), so the
// reply is queued when send() returns and a non-blocking recv() finds it.
LinkQuery query_can_state(int fd, int ifindex, std::uint32_t seq, unsigned char* buf, std::uint32_t* can_state) {
  struct Request {
    nlmsghdr nh;
    ifinfomsg ifi;
  };
  Request req{};
  req.nh.nlmsg_len = static_cast<std::uint32_t>(sizeof(Request));
  req.nh.nlmsg_type = RTM_GETLINK;
  req.nh.nlmsg_flags = NLM_F_REQUEST;
  req.nh.nlmsg_seq = seq;
  req.ifi.ifi_family = AF_UNSPEC;
  req.ifi.ifi_index = ifindex;
  if (::send(fd, &req, sizeof(req), MSG_DONTWAIT) != static_cast<ssize_t>(sizeof(req))) {
    return LinkQuery::kUnanswered;
  }
  // A few reads: replies to earlier queries that were given up on may still be queued first.
  for (int attempt = 0; attempt < 4; ++attempt) {
    const ssize_t n = ::recv(fd, buf, kNetlinkBufBytes, MSG_DONTWAIT | MSG_TRUNC);
    if (n < 0) {
      const int err = errno;
      if (err == EINTR) {
        continue;
      }
      return LinkQuery::kUnanswered;  // EAGAIN: no reply (yet); ENOBUFS: our queue overflowed
    }
    const auto len = static_cast<std::size_t>(n);
    if (len > kNetlinkBufBytes) {
      return LinkQuery::kUnanswered;  // truncated (MSG_TRUNC gave the real size)
    }
    std::size_t off = 0U;
    while ((len - off) >= sizeof(nlmsghdr)) {
      nlmsghdr nh{};
      std::memcpy(&nh, buf + off, sizeof(nh));
      if ((nh.nlmsg_len < sizeof(nlmsghdr)) || (nh.nlmsg_len > (len - off))) {
        break;
      }
      if (nh.nlmsg_seq == seq) {
        if (nh.nlmsg_type != RTM_NEWLINK) {
          return LinkQuery::kUnanswered;  // NLMSG_ERROR, e.g. the interface is gone
        }
        const std::size_t hdr = align4(sizeof(nlmsghdr));
        return parse_link(buf + off + hdr, nh.nlmsg_len - hdr, ifindex, can_state);
      }
      off += align4(nh.nlmsg_len);
    }
  }
  return LinkQuery::kUnanswered;
}

// enum can_state (linux/can/netlink.h) to BusState. STOPPED and SLEEPING are not bus states: the
// interface is down or asleep, which send() reports as an I/O error (ENETDOWN), so they leave
// the state alone (false).
bool to_bus_state(std::uint32_t can_state, BusState* out) {
  switch (can_state) {
    case CAN_STATE_ERROR_ACTIVE:
      *out = BusState::kErrorActive;
      return true;
    case CAN_STATE_ERROR_WARNING:
      *out = BusState::kErrorWarning;
      return true;
    case CAN_STATE_ERROR_PASSIVE:
      *out = BusState::kErrorPassive;
      return true;
    case CAN_STATE_BUS_OFF:
      *out = BusState::kBusOff;
      return true;
    default:
      return false;
  }
}

// The netlink side of a port: the socket, the interface and a reply buffer. Absent (fd -1) when
// the interface reports no IFLA_CAN_STATE. Owns the socket, so it is closed on every path.
struct LinkStateSource {
  LinkStateSource() = default;
  ~LinkStateSource() {
    if (fd >= 0) {
      static_cast<void>(::close(fd));  // as in UniqueFd
    }
  }
  LinkStateSource(LinkStateSource&& other) noexcept
      : fd(std::exchange(other.fd, -1)), ifindex(other.ifindex), buf(std::move(other.buf)) {}
  LinkStateSource(const LinkStateSource&) = delete;
  LinkStateSource& operator=(const LinkStateSource&) = delete;
  LinkStateSource& operator=(LinkStateSource&&) = delete;

  int fd{-1};
  int ifindex{0};
  std::unique_ptr<unsigned char[]> buf;
};

class SocketCanPort final : public CanPort {
 public:
  SocketCanPort(int data_fd, int err_fd, bool fd_capable, LinkStateSource link, BusState initial, std::string port_name)
      : data_fd_(data_fd),
        err_fd_(err_fd),
        fd_capable_(fd_capable),
        link_(std::move(link)),
        name_(std::move(port_name)),
        state_(initial) {}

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
      ++counters_.tx_bus_off;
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
        // A stopped queue is also what a bus-off controller looks like. If its BUSOFF frame was
        // lost, only the netlink state can tell the two apart (rate-limited: a full queue under
        // load is normal and must not cost a netlink round trip per send).
        if ((err == ENOBUFS) && resync_due(now_ns())) {
          resync_state();
          if (state_ == BusState::kBusOff) {
            ++counters_.tx_bus_off;
            return PortStatus::kBusOff;
          }
        }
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
    if (rx_.empty()) {
      poll_errors();  // once per batch: the state is fresh whenever the frames run out
    }
    for (int skipped = 0; skipped < kMaxSkippedFramesPerReceive; ++skipped) {
      if (rx_.empty()) {
        const detail::RxBatch::Fill got = rx_.refill(data_fd_, 0, false);
        if (got == detail::RxBatch::Fill::kEmpty) {
          return PortStatus::kWouldBlock;
        }
        if (got == detail::RxBatch::Fill::kError) {
          ++counters_.io_errors;
          return PortStatus::kIoError;
        }
      }
      const unsigned i = rx_.take();
      msghdr& msg = rx_.header(i);
      const canfd_frame& cfd = rx_.frame(i);
      const auto n = static_cast<ssize_t>(rx_.length(i));
      counters_.rx_overflow += new_drops(msg, last_data_drops_);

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
      if (!filters_.accepts(id)) {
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
    return PortStatus::kWouldBlock;  // skip budget spent: "nothing more this cycle"
  }

  [[nodiscard]] PortStatus set_filters(const Filter* filters, std::size_t n) override {
    const PortStatus ok = FilterSet::check(filters, n);
    if (ok != PortStatus::kOk) {
      return ok;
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
    return filters_.assign(filters, n);
  }

  [[nodiscard]] BusState bus_state() const override { return state_; }
  [[nodiscard]] const PortCounters& counters() const override { return counters_; }
  [[nodiscard]] const char* name() const override { return name_.c_str(); }

 private:
  void poll_errors() {
    bool drained = false;
    for (int i = 0; i < kMaxErrorFramesPerPoll; ++i) {
      can_frame cf{};
      iovec iov{};
      iov.iov_base = &cf;
      iov.iov_len = sizeof(cf);
      alignas(cmsghdr) unsigned char control[CMSG_SPACE(sizeof(std::uint32_t))];
      msghdr msg{};
      msg.msg_iov = &iov;
      msg.msg_iovlen = 1U;
      msg.msg_control = control;
      msg.msg_controllen = sizeof(control);
      const ssize_t n = ::recvmsg(err_fd_, &msg, MSG_DONTWAIT);
      if (n < 0) {
        const int err = errno;
        if (err == EINTR) {
          continue;
        }
        if ((err == EAGAIN) || (err == EWOULDBLOCK)) {
          drained = true;
        } else {
          ++counters_.io_errors;
        }
        break;
      }
      // Error frames the kernel dropped because this socket's queue was full: what they said is
      // unknown, so they are counted in error_frames (the bus did produce them) and the state is
      // re-derived from netlink.
      const std::uint32_t lost = new_drops(msg, last_error_drops_);
      if (lost != 0U) {
        counters_.error_frames += lost;
        resync_wanted_ = true;
      }
      // Error frames are always classic frames with CAN_ERR_FLAG; the socket has no data filter,
      // so anything else would be a kernel surprise and is ignored.
      if ((static_cast<std::size_t>(n) == kClassicMtu) && ((cf.can_id & CAN_ERR_FLAG) != 0U)) {
        apply_error_frame(cf.can_id, cf.data);
      }
    }
    if (link_.fd < 0) {
      return;  // no IFLA_CAN_STATE for this interface: error frames are all there is
    }
    if (!drained) {
      // Budget spent with frames still queued: the state lags behind until they are read.
      resync_wanted_ = true;
    }
    if (resync_wanted_ || ((state_ == BusState::kBusOff) && resync_due(now_ns()))) {
      resync_state();
      // Only a query made after the queue ran empty is newer than every frame still to come;
      // until then, each call asks again (bounded by the budget above).
      if (drained) {
        resync_wanted_ = false;
      }
    }
  }

  [[nodiscard]] bool resync_due(std::int64_t now) const {
    return (link_.fd >= 0) && ((now - last_resync_ns_) >= kResyncPeriodNs);
  }

  // Replaces the state with the controller's own (IFLA_CAN_STATE). A transition found this way is
  // counted like one reported by an error frame: it did happen, only its report was lost.
  void resync_state() {
    last_resync_ns_ = now_ns();
    std::uint32_t can_state = 0U;
    ++netlink_seq_;
    if (query_can_state(link_.fd, link_.ifindex, netlink_seq_, link_.buf.get(), &can_state) != LinkQuery::kState) {
      return;  // keep what the error frames said; the next resync tries again
    }
    BusState next = state_;
    if (to_bus_state(can_state, &next)) {
      enter(next);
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
  // returns the increase since the last value seen on this socket (*last).
  static std::uint32_t new_drops(msghdr& msg, std::uint32_t& last) {
    std::uint32_t added = 0U;
    for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
      if ((c->cmsg_level == SOL_SOCKET) && (c->cmsg_type == SO_RXQ_OVFL) &&
          (c->cmsg_len >= CMSG_LEN(sizeof(std::uint32_t)))) {
        std::uint32_t total = 0U;
        std::memcpy(&total, CMSG_DATA(c), sizeof(total));
        // Unsigned subtraction stays right across the counter's wrap-around.
        added = static_cast<std::uint32_t>(added + static_cast<std::uint32_t>(total - last));
        last = total;
      }
    }
    return added;
  }

  int data_fd_;
  int err_fd_;
  bool fd_capable_;
  LinkStateSource link_;
  std::string name_;
  BusState state_;
  PortCounters counters_{};
  FilterSet filters_{};
  std::uint32_t last_data_drops_{0U};
  std::uint32_t last_error_drops_{0U};
  bool resync_wanted_{false};
  std::int64_t last_resync_ns_{0};
  std::uint32_t netlink_seq_{0U};
  detail::RxBatch rx_{};
};

// Opens, configures and binds one raw socket; on failure fills *error and returns -1.
int open_raw_socket(const std::string& ifname, std::string* error) {
  const int s = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (s >= 0) {
    return s;
  }
  const int err = errno;
  if (err == EAFNOSUPPORT) {
    *error = "socketcan: cannot open '" + ifname +
             "': this kernel has no CAN support (socket(AF_CAN) failed: " + errno_text(err) +
             "): load it with `modprobe can can-raw` (and `modprobe vcan` for a virtual bus), or use " + kUdpFallback +
             " instead";
  } else if (err == EPROTONOSUPPORT) {
    *error = "socketcan: cannot open '" + ifname + "': the kernel has AF_CAN but no raw CAN protocol (" +
             errno_text(err) + "): load it with `modprobe can-raw`, or use " + kUdpFallback + " instead";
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

// Opens the netlink side and reads the interface's state once. When the interface has no
// IFLA_CAN_STATE (vcan), or netlink does not answer, the port works from error frames alone and
// the source comes back empty; that is not an error.
LinkStateSource open_link_state(int ifindex, BusState* initial) {
  LinkStateSource src;
  UniqueFd fd(::socket(AF_NETLINK, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, NETLINK_ROUTE));
  if (fd.get() < 0) {
    return src;
  }
  src.buf = std::make_unique<unsigned char[]>(kNetlinkBufBytes);
  std::uint32_t can_state = 0U;
  if (query_can_state(fd.get(), ifindex, 0U, src.buf.get(), &can_state) != LinkQuery::kState) {
    src.buf.reset();
    return src;
  }
  static_cast<void>(to_bus_state(can_state, initial));  // STOPPED/SLEEPING: keep error-active
  src.fd = fd.release();
  src.ifindex = ifindex;
  return src;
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
    const int err = errno;
    return fail("socketcan: cannot read the link type of '" + name + "': " + errno_text(err));
  }
  if (ifr.ifr_hwaddr.sa_family != ARPHRD_CAN) {
    return fail("socketcan: '" + name + "' is not a CAN interface (link type " +
                std::to_string(ifr.ifr_hwaddr.sa_family) + "): use a CAN interface such as can0 or vcan0");
  }
  if (::ioctl(data.get(), SIOCGIFFLAGS, &ifr) != 0) {
    const int err = errno;
    return fail("socketcan: cannot read the flags of '" + name + "': " + errno_text(err));
  }
  if ((static_cast<unsigned int>(ifr.ifr_flags) & IFF_UP) == 0U) {
    // Binding would succeed, but every send would fail with ENETDOWN: say so now, with the fix.
    return fail("socketcan: interface '" + name + "' is down: bring it up with `ip link set " + name +
                " up type can bitrate 1000000 dbitrate 5000000 fd on` (or `ip link set " + name + " up` for vcan)");
  }
  if (::ioctl(data.get(), SIOCGIFMTU, &ifr) != 0) {
    const int err = errno;
    return fail("socketcan: cannot read the MTU of '" + name + "': " + errno_text(err));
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
    const int err = errno;
    return fail("socketcan: configuring the data socket for '" + name + "' failed: " + errno_text(err));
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
      !set_option(errors.get(), SOL_CAN_RAW, CAN_RAW_ERR_FILTER, kErrorMask) ||
      !set_option(errors.get(), SOL_SOCKET, SO_RXQ_OVFL, on)) {
    const int err = errno;
    return fail("socketcan: configuring the error socket for '" + name + "' failed: " + errno_text(err));
  }
  // A larger queue for the error frames; both calls failing only leaves the default size, and
  // any loss is still counted and resynced, so neither failure is fatal.
  if (!set_option(errors.get(), SOL_SOCKET, SO_RCVBUFFORCE, kErrorRcvBufRequest)) {
    if (!set_option(errors.get(), SOL_SOCKET, SO_RCVBUF, kErrorRcvBufRequest)) {
      // Keeps the default (net.core.rmem_default).
    }
  }
  if (!bind_to(errors.get(), static_cast<int>(index))) {
    const int err = errno;
    return fail("socketcan: bind of the error socket to '" + name + "' failed: " + errno_text(err));
  }

  // After the error socket is bound, so no state change can fall between the initial read and
  // the first error frame.
  BusState initial = BusState::kErrorActive;
  LinkStateSource link = open_link_state(static_cast<int>(index), &initial);

  OpenResult r;
  r.port = std::make_unique<SocketCanPort>(data.get(), errors.get(), fd_capable, std::move(link), initial,
                                           "socketcan:" + name);
  // Ownership moves only once the port exists, so a failed allocation still closes both.
  static_cast<void>(data.release());
  static_cast<void>(errors.release());
  return r;
}

}  // namespace cdli::can
