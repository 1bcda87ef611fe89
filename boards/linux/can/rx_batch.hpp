// SPDX-License-Identifier: Apache-2.0
#pragma once
// The Linux backends' receive batch: one recvmmsg reads up to kCapacity datagrams into fixed
// buffers, which the port then hands out one per receive() call. Each entry has room for one
// canfd_frame, its sender's address (UDP) and the SO_RXQ_OVFL drop counter. No allocation; one
// thread at a time, as the port.

#include <linux/can.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/uio.h>

#include <array>
#include <cerrno>
#include <cstdint>

namespace cdli::can::detail {

class RxBatch {
 public:
  static constexpr unsigned kCapacity = 16U;
  enum class Fill : std::uint8_t { kRead, kEmpty, kError };

  // Reads what is queued on `fd` (never waits: MSG_DONTWAIT is added), up to kCapacity
  // datagrams; EINTR is retried. kRead: at least one, the batch starts over from the first.
  // `with_source`: record each sender's IPv4 address (UDP; a CAN socket has none to give).
  [[nodiscard]] Fill refill(int fd, int flags, bool with_source) {
    pos_ = 0U;
    count_ = 0U;
    for (unsigned i = 0U; i < kCapacity; ++i) {
      iov_[i] = iovec{&frames_[i], sizeof(canfd_frame)};
      msghdr& m = msgs_[i].msg_hdr;
      m = msghdr{};
      if (with_source) {
        m.msg_name = &sources_[i];
        m.msg_namelen = sizeof(sockaddr_in);
      }
      m.msg_iov = &iov_[i];
      m.msg_iovlen = 1U;
      m.msg_control = control_[i].bytes;
      m.msg_controllen = sizeof(control_[i].bytes);
      msgs_[i].msg_len = 0U;
    }
    for (;;) {
      const int n = ::recvmmsg(fd, msgs_.data(), kCapacity, flags | MSG_DONTWAIT, nullptr);
      if (n > 0) {
        count_ = static_cast<unsigned>(n);
        return Fill::kRead;
      }
      if (n == 0) {
        return Fill::kEmpty;
      }
      const int err = errno;
      if ((err == EAGAIN) || (err == EWOULDBLOCK)) {
        return Fill::kEmpty;
      }
      if (err != EINTR) {
        return Fill::kError;
      }
    }
  }

  [[nodiscard]] bool empty() const { return pos_ == count_; }
  // The next unread entry's index; call only when !empty().
  [[nodiscard]] unsigned take() { return pos_++; }

  [[nodiscard]] const canfd_frame& frame(unsigned i) const { return frames_[i]; }
  // The entry's header: msg_flags, msg_namelen and the ancillary data as recvmsg leaves them.
  [[nodiscard]] msghdr& header(unsigned i) { return msgs_[i].msg_hdr; }
  // The datagram's size (its real size with MSG_TRUNC in the flags, else the bytes copied).
  [[nodiscard]] unsigned length(unsigned i) const { return msgs_[i].msg_len; }
  [[nodiscard]] const sockaddr_in& source(unsigned i) const { return sources_[i]; }

 private:
  struct alignas(cmsghdr) Control {
    unsigned char bytes[CMSG_SPACE(sizeof(std::uint32_t))];
  };
  std::array<canfd_frame, kCapacity> frames_{};
  std::array<sockaddr_in, kCapacity> sources_{};
  std::array<iovec, kCapacity> iov_{};
  std::array<mmsghdr, kCapacity> msgs_{};
  std::array<Control, kCapacity> control_{};
  unsigned pos_{0U};
  unsigned count_{0U};
};

}  // namespace cdli::can::detail
