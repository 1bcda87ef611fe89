// SPDX-License-Identifier: Apache-2.0
#include "fdcan.hpp"

#include "board.hpp"
#include "clock_tree.hpp"
#include "drivers.hpp"
#include "regs.hpp"

namespace cdli::board::stm32g474 {

namespace {

using namespace cdli::board::stm32g474::reg;

Fdcan& fdcan() {
  return at<Fdcan>(kFdcan1);
}

// Message RAM words of FDCAN1: 32-bit accesses only (RM0440 44.3.3).
R& mram(std::uint32_t word_index) {
  return word(kSramCan + 4U * word_index);
}

constexpr std::uint32_t kMramWords = kSramCanPerInstance / 4U;
constexpr std::uint32_t kInitTimeoutCycles = kSysclkHz / 1000U;  // 1 ms: INIT crosses clock domains
constexpr std::uint32_t kLoopbackTimeoutUs = 2000U;              // one 64-byte FD frame is ~150 us
constexpr std::uint32_t kLoopbackId = 0x5A5U;

[[nodiscard]] constexpr std::uint32_t nbtp(const BitTiming& t) {
  return ((t.sjw - 1U) << 25U) | ((t.brp - 1U) << 16U) | ((t.tseg1 - 1U) << 8U) | (t.tseg2 - 1U);
}
[[nodiscard]] constexpr std::uint32_t dbtp(const BitTiming& t) {
  return kDbtpTdc | ((t.brp - 1U) << 16U) | ((t.tseg1 - 1U) << 8U) | ((t.tseg2 - 1U) << 4U) | (t.sjw - 1U);
}

}  // namespace

bool FdcanPort::enter_init() {
  auto& c = fdcan();
  c.CCCR |= kCccrInit;
  if (!wait_cycles([&c] { return (c.CCCR & kCccrInit) != 0U; }, kInitTimeoutCycles)) {
    return false;
  }
  c.CCCR |= kCccrCce;  // configuration change enable: unlocks NBTP, DBTP, TDCR, RXGFC, TXBC, TEST
  return true;
}

void FdcanPort::leave_init() {
  auto& c = fdcan();
  c.CCCR &= ~(kCccrCce | kCccrInit);  // the controller joins after 11 recessive bits
}

void FdcanPort::write_filters() {
  // Classic filter + mask elements, matches to Rx FIFO 0; with a list installed everything else
  // is rejected in hardware, so foreign traffic never costs the loop a FIFO read.
  for (std::size_t i = 0U; i < n_filters_; ++i) {
    const std::uint32_t id = filters_[i].id & can::kMaxStdId;
    const std::uint32_t mask = filters_[i].mask & can::kMaxStdId;
    mram(kMramStdFilterWords + static_cast<std::uint32_t>(i)) = kSfeClassic | kSfeToFifo0 | (id << 16U) | mask;
  }
  const std::uint32_t anfs = (n_filters_ == 0U) ? 0U : kRxgfcAnfsReject;  // 00: accept into FIFO 0
  fdcan().RXGFC = (static_cast<std::uint32_t>(n_filters_) << kRxgfcLssShift) | anfs | kRxgfcAnfeReject | kRxgfcRrfs |
                  kRxgfcRrfe;  // extended IDs and remote frames are never ours
}

bool FdcanPort::init() {
  auto& rcc = at<Rcc>(kRcc);
  rcc.CCIPR = (rcc.CCIPR & ~kCcipFdcanMask) | kCcipFdcanPclk1;
  rcc.APB1ENR1 |= kApb1Fdcan;
  (void)rcc.APB1ENR1;
  gpio_alternate(kPinCanRx, true);
  gpio_alternate(kPinCanTx, false);
  if (!enter_init()) {
    return false;
  }
  auto& c = fdcan();
  // CAN FD with bit-rate switching, ISO CRC (NISO = 0), automatic retransmission (DAR = 0).
  c.CCCR = (c.CCCR & ~(kCccrDar | kCccrMon | kCccrTest)) | kCccrFdoe | kCccrBrse;
  c.NBTP = nbtp(kNominal);
  c.DBTP = dbtp(kData);
  c.TDCR = (kTdcOffset << 8U) | kTdcFilter;
  c.TXBC = 0U;  // TFQM = 0: Tx FIFO, so frames leave in queue order
  for (std::uint32_t i = 0U; i < kMramWords; ++i) {
    mram(i) = 0U;  // the RAM powers up random; stale filter elements would match
  }
  n_filters_ = 0U;
  write_filters();
  c.IR = 0xFFFFFFFFU;  // no interrupt is enabled; the flags are polled and cleared by writing 1
  loopback_ok_ = loopback_test();
  if (!enter_init()) {
    return false;
  }
  leave_init();
  return loopback_ok_;
}

bool FdcanPort::loopback_test() {
  auto& c = fdcan();
  // Internal loopback (RM0440 44.3.1 "Test modes"): TEST and MON in CCCR, LBCK in TEST. The TX
  // pin stays recessive, so the bus never sees the frame.
  c.CCCR |= kCccrTest | kCccrMon;
  c.TEST = kTestLbck;
  leave_init();
  can::Frame probe{};
  probe.id = kLoopbackId;
  probe.len = 64U;
  probe.flags = static_cast<std::uint8_t>(can::kFlagFd | can::kFlagBrs);
  for (std::uint8_t i = 0U; i < probe.len; ++i) {
    probe.data[i] = static_cast<std::uint8_t>(0xA5U ^ i);
  }
  bool ok = false;
  if ((c.TXFQS & kTxfqsFull) == 0U) {
    const std::uint32_t put = (c.TXFQS >> kTxfqsPutShift) & 3U;
    write_tx(put, probe);
    c.TXBAR = 1U << put;
    const std::uint32_t t0 = clock_.now_us();
    while (((c.RXF0S & kRxf0sFillMask) == 0U) &&
           (static_cast<std::uint32_t>(clock_.now_us() - t0) < kLoopbackTimeoutUs)) {
    }
    if ((c.RXF0S & kRxf0sFillMask) != 0U) {
      const std::uint32_t get = (c.RXF0S >> kRxf0sGetShift) & 3U;
      can::Frame back{};
      ok = read_rx(get, back) && (back.id == probe.id) && (back.len == probe.len) && (back.flags == probe.flags);
      for (std::uint8_t i = 0U; ok && (i < probe.len); ++i) {
        ok = back.data[i] == probe.data[i];
      }
      c.RXF0A = get;
    }
  }
  if (!enter_init()) {
    return false;
  }
  c.TEST = 0U;
  c.CCCR &= ~(kCccrTest | kCccrMon);
  return ok;
}

void FdcanPort::write_tx(std::uint32_t index, const can::Frame& f) {
  const std::uint32_t base = kMramTxBufWords + index * kMramElementWords;
  mram(base) = (f.id & can::kMaxStdId) << kElemStdIdShift;
  std::uint32_t t1 = static_cast<std::uint32_t>(can::len_to_dlc(f.len)) << kElemDlcShift;
  if (f.is_fd()) {
    t1 |= kElemFdf;
  }
  if (f.brs()) {
    t1 |= kElemBrs;
  }
  mram(base + 1U) = t1;  // EFC = 0: no Tx event stored
  const std::uint32_t words = (static_cast<std::uint32_t>(f.len) + 3U) / 4U;
  for (std::uint32_t w = 0U; w < words; ++w) {
    std::uint32_t v = 0U;
    for (std::uint32_t b = 0U; b < 4U; ++b) {
      const std::uint32_t i = 4U * w + b;
      v |= static_cast<std::uint32_t>((i < f.len) ? f.data[i] : 0U) << (8U * b);
    }
    mram(base + 2U + w) = v;
  }
}

bool FdcanPort::read_rx(std::uint32_t index, can::Frame& f) {
  const std::uint32_t base = kMramRxFifo0Words + index * kMramElementWords;
  const std::uint32_t r0 = mram(base);
  const std::uint32_t r1 = mram(base + 1U);
  if ((r0 & (kElemXtd | kElemRtr)) != 0U) {
    return false;  // the global filter rejects both; seeing one means the RAM or config is wrong
  }
  f.id = (r0 >> kElemStdIdShift) & can::kMaxStdId;
  const auto dlc = static_cast<std::uint8_t>((r1 >> kElemDlcShift) & 0xFU);
  const bool fd = (r1 & kElemFdf) != 0U;
  // A classic frame may carry DLC 9..15; it still has 8 bytes.
  f.len = fd ? can::dlc_to_len(dlc) : ((dlc > 8U) ? static_cast<std::uint8_t>(8U) : dlc);
  f.flags = can::kFlagNone;
  if (fd) {
    f.flags = static_cast<std::uint8_t>(f.flags | can::kFlagFd);
    if ((r1 & kElemBrs) != 0U) {
      f.flags = static_cast<std::uint8_t>(f.flags | can::kFlagBrs);
    }
    if ((r0 & kElemEsi) != 0U) {
      f.flags = static_cast<std::uint8_t>(f.flags | can::kFlagEsi);
    }
  }
  const std::uint32_t words = (static_cast<std::uint32_t>(f.len) + 3U) / 4U;
  for (std::uint32_t w = 0U; w < words; ++w) {
    const std::uint32_t v = mram(base + 2U + w);
    for (std::uint32_t b = 0U; b < 4U; ++b) {
      const std::uint32_t i = 4U * w + b;
      if (i < f.len) {
        f.data[i] = static_cast<std::uint8_t>((v >> (8U * b)) & 0xFFU);
      }
    }
  }
  return can::is_valid_frame(f);
}

void FdcanPort::service() {
  auto& c = fdcan();
  const std::uint32_t psr = c.PSR;
  const std::uint32_t now = clock_.now_us();
  if ((psr & kPsrBo) != 0U) {
    if (!bus_off_) {
      // Bus-off: the controller has set CCCR.INIT itself and stopped transmitting.
      bus_off_ = true;
      bus_off_since_us_ = now;
      ++counters_.bus_off_events;
    } else if ((static_cast<std::uint32_t>(now - bus_off_since_us_) >= kBusOffRestartUs) &&
               ((c.CCCR & kCccrInit) != 0U)) {
      // Restart (RM0440 44.3.2 "Bus-off recovery"): clearing INIT starts the 129 x 11 recessive
      // bit sequence, after which PSR.BO clears and the node is error-active again.
      c.CCCR &= ~(kCccrCce | kCccrInit);
      ++restarts_;
    }
  } else {
    bus_off_ = false;
  }
  const bool ep = (psr & kPsrEp) != 0U;
  if (ep && !error_passive_) {
    ++counters_.error_passive_events;
  }
  error_passive_ = ep;
  const std::uint32_t ir = c.IR;
  if ((ir & kIrRf0l) != 0U) {
    ++counters_.rx_overflow;  // a frame arrived to a full FIFO 0 and was lost
  }
  if ((ir & (kIrRf0l | kIrEp | kIrBo)) != 0U) {
    ++counters_.error_frames;
    c.IR = ir & (kIrRf0l | kIrEp | kIrBo);
  }
}

can::PortStatus FdcanPort::send(const can::Frame& frame) {
  if (!can::is_valid_frame(frame)) {
    ++counters_.tx_invalid;
    return can::PortStatus::kInvalidFrame;
  }
  auto& c = fdcan();
  if (bus_off_ || ((c.PSR & kPsrBo) != 0U)) {
    ++tx_bus_off_;
    return can::PortStatus::kBusOff;
  }
  const std::uint32_t fqs = c.TXFQS;
  if ((fqs & kTxfqsFull) != 0U) {
    ++counters_.tx_would_block;
    return can::PortStatus::kWouldBlock;
  }
  const std::uint32_t put = (fqs >> kTxfqsPutShift) & 3U;
  write_tx(put, frame);
  c.TXBAR = 1U << put;
  ++counters_.tx_frames;
  return can::PortStatus::kOk;
}

can::PortStatus FdcanPort::receive(can::Frame& frame) {
  service();
  auto& c = fdcan();
  // At most the FIFO's three elements per call: a flood of bad frames cannot stretch a tick.
  for (std::uint32_t k = 0U; k < kMramFifoElements; ++k) {
    const std::uint32_t s = c.RXF0S;
    if ((s & kRxf0sFillMask) == 0U) {
      return can::PortStatus::kWouldBlock;
    }
    const std::uint32_t get = (s >> kRxf0sGetShift) & 3U;
    const bool ok = read_rx(get, frame);
    c.RXF0A = get;  // frees the element
    if (!ok) {
      ++counters_.rx_invalid;
      continue;
    }
    if (!can::filters_accept(filters_, n_filters_, frame.id)) {
      ++counters_.rx_filtered;  // only while filters change: the hardware list is the same set
      continue;
    }
    ++counters_.rx_frames;
    return can::PortStatus::kOk;
  }
  return can::PortStatus::kWouldBlock;
}

can::PortStatus FdcanPort::set_filters(const can::Filter* filters, std::size_t n) {
  if (n > can::kMaxFilters) {
    return can::PortStatus::kTooManyFilters;
  }
  static_assert(can::kMaxFilters <= kMramStdFilters, "every CanPort filter fits a hardware element");
  for (std::size_t i = 0U; i < n; ++i) {
    filters_[i] = filters[i];
  }
  n_filters_ = n;
  // RXGFC is writable only in INIT with CCE; entering INIT drops queued transmissions, so the
  // core installs its filters once, before its first frame.
  if (!enter_init()) {
    ++counters_.io_errors;
    return can::PortStatus::kIoError;
  }
  write_filters();
  leave_init();
  return can::PortStatus::kOk;
}

can::BusState FdcanPort::bus_state() const {
  if (!loopback_ok_) {
    return can::BusState::kBusOff;  // never came up: the self-test's CAN check fails
  }
  const std::uint32_t psr = fdcan().PSR;
  if ((psr & kPsrBo) != 0U) {
    return can::BusState::kBusOff;
  }
  if ((psr & kPsrEp) != 0U) {
    return can::BusState::kErrorPassive;
  }
  if ((psr & kPsrEw) != 0U) {
    return can::BusState::kErrorWarning;
  }
  return can::BusState::kErrorActive;
}

}  // namespace cdli::board::stm32g474
