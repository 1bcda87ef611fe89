// SPDX-License-Identifier: Apache-2.0
#include "drivers.hpp"

#include "clock_tree.hpp"
#include "regs.hpp"

namespace cdli::board::stm32g474 {

namespace {

reg::Gpio& port(const Pin& p) {
  return reg::at<reg::Gpio>(p.port);
}

void enable_port_clock(const Pin& p) {
  auto& rcc = reg::at<reg::Rcc>(reg::kRcc);
  const std::uint32_t bit = (p.port == kPortA)   ? reg::kAhb2GpioA
                            : (p.port == kPortB) ? reg::kAhb2GpioB
                                                 : reg::kAhb2GpioC;
  rcc.AHB2ENR |= bit;
  (void)rcc.AHB2ENR;  // the enable is effective two AHB cycles later: read it back
}

void set_mode(const Pin& p, std::uint32_t mode) {
  auto& g = port(p);
  const std::uint32_t shift = 2U * p.pin;
  g.MODER = (g.MODER & ~(3U << shift)) | (mode << shift);
}

void set_pull(const Pin& p, std::uint32_t pull) {
  auto& g = port(p);
  const std::uint32_t shift = 2U * p.pin;
  g.PUPDR = (g.PUPDR & ~(3U << shift)) | (pull << shift);
}

constexpr std::uint32_t kModeInput = 0U;
constexpr std::uint32_t kModeOutput = 1U;
constexpr std::uint32_t kModeAlternate = 2U;
constexpr std::uint32_t kModeAnalog = 3U;
constexpr std::uint32_t kPullUp = 1U;
constexpr std::uint32_t kPullDown = 2U;

float clampf(float x, float lo, float hi) {
  if (!(x >= lo)) return lo;  // NaN too
  return (x > hi) ? hi : x;
}

}  // namespace

void gpio_write(const Pin& p, bool high) {
  // BSRR: set in bits 15:0, reset in bits 31:16, atomic with no read-modify-write.
  port(p).BSRR = high ? (1U << p.pin) : (1U << (p.pin + 16U));
}

bool gpio_read(const Pin& p) {
  return (port(p).IDR & (1U << p.pin)) != 0U;
}

void gpio_output(const Pin& p, bool high) {
  enable_port_clock(p);
  gpio_write(p, high);  // the level first, so the pin never glitches to the other state
  set_mode(p, kModeOutput);
}

void gpio_input_pulldown(const Pin& p) {
  enable_port_clock(p);
  set_pull(p, kPullDown);
  set_mode(p, kModeInput);
}

void gpio_alternate(const Pin& p, bool pull_up) {
  enable_port_clock(p);
  auto& g = port(p);
  const std::uint32_t idx = p.pin / 8U;
  const std::uint32_t shift = 4U * (p.pin % 8U);
  g.AFR[idx] = (g.AFR[idx] & ~(0xFU << shift)) | (static_cast<std::uint32_t>(p.af) << shift);
  g.OSPEEDR |= (3U << (2U * p.pin));  // very high speed: 5 Mbit/s edges on FDCAN TX
  set_pull(p, pull_up ? kPullUp : 0U);
  set_mode(p, kModeAlternate);
}

void gpio_analog(const Pin& p) {
  enable_port_clock(p);
  set_pull(p, 0U);
  set_mode(p, kModeAnalog);
}

void force_safe_outputs() {
  // Brake coil off (spring brake holds), drive disabled, command at 0 A (50 % duty).
  gpio_write(kPinBrake, false);
  gpio_write(kPinEnable, false);
  reg::at<reg::Tim>(reg::kTim1).CCR1 = (kPwmArr + 1U) / 2U;
}

// ---- UsClock: TIM2 ----
void UsClock::init() {
  auto& rcc = reg::at<reg::Rcc>(reg::kRcc);
  rcc.APB1ENR1 |= reg::kApb1Tim2;
  (void)rcc.APB1ENR1;
  auto& t = reg::at<reg::Tim>(reg::kTim2);
  t.CR1 = 0U;
  t.PSC = kUsTimerPrescaler - 1U;
  t.ARR = 0xFFFFFFFFU;
  t.EGR = reg::kTimEgrUg;  // loads PSC now rather than at the first overflow
  t.CR1 = reg::kTimCr1Cen;
}

std::uint32_t UsClock::now_us() {
  return reg::at<reg::Tim>(reg::kTim2).CNT;
}

// ---- QuadEncoder: TIM5 ----
void QuadEncoder::init() {
  auto& rcc = reg::at<reg::Rcc>(reg::kRcc);
  rcc.APB1ENR1 |= reg::kApb1Tim5;
  (void)rcc.APB1ENR1;
  gpio_alternate(kPinEncA, true);
  gpio_alternate(kPinEncB, true);
  auto& t = reg::at<reg::Tim>(reg::kTim5);
  t.CR1 = 0U;
  // TI1/TI2 as inputs, digital filter 0011 (fCK_INT, N = 8: 47 ns at 170 MHz, well under the
  // 0.73 us between counts at 5000 rpm x 16384 counts/rev).
  t.CCMR1 =
      reg::kTimCcmr1Cc1sTi1 | reg::kTimCcmr1Cc2sTi2 | (3U << reg::kTimCcmr1Ic1fShift) | (3U << reg::kTimCcmr1Ic2fShift);
  t.CCER = 0U;  // both polarities non-inverted
  t.SMCR = reg::kTimSmcrEncoder3;
  t.ARR = 0xFFFFFFFFU;
  t.CNT = 0U;
  t.CR1 = reg::kTimCr1Cen;
}

std::uint32_t QuadEncoder::count() {
  return reg::at<reg::Tim>(reg::kTim5).CNT;
}

bool QuadEncoder::healthy() {
  return (reg::at<reg::Tim>(reg::kTim5).CR1 & reg::kTimCr1Cen) != 0U;
}

// ---- AnalogFrontEnd: ADC1 injected group ----
bool AnalogFrontEnd::init(fw::hal::Clock& clock) {
  auto& rcc = reg::at<reg::Rcc>(reg::kRcc);
  rcc.AHB2ENR |= reg::kAhb2Adc12;
  (void)rcc.AHB2ENR;
  gpio_analog(kPinTension);
  gpio_analog(kPinImon);
  gpio_analog(kPinTemp);
  gpio_analog(kPinVbus);
  reg::at<reg::AdcCommon>(reg::kAdc12Common).CCR = reg::kAdcCcrCkmodeHclkDiv4;
  auto& adc = reg::at<reg::Adc>(reg::kAdc1);
  // Out of deep power-down, regulator on, then t_ADCVREG_STUP (20 us, datasheet) before ADCAL.
  adc.CR = 0U;
  adc.CR = reg::kAdcCrAdvregen;
  const std::uint32_t t0 = clock.now_us();
  for (std::uint32_t i = 0U; (i < 100000U) && (static_cast<std::uint32_t>(clock.now_us() - t0) < 25U); ++i) {
  }
  adc.CR = reg::kAdcCrAdvregen | reg::kAdcCrAdcal;  // single-ended calibration (ADCALDIF = 0)
  if (!wait_cycles([&adc] { return (adc.CR & reg::kAdcCrAdcal) == 0U; }, kSysclkHz / 1000U)) {
    return false;
  }
  adc.ISR = reg::kAdcIsrAdrdy;  // write-1-to-clear
  adc.CR = reg::kAdcCrAdvregen | reg::kAdcCrAden;
  if (!wait_cycles([&adc] { return (adc.ISR & reg::kAdcIsrAdrdy) != 0U; }, kSysclkHz / 1000U)) {
    return false;
  }
  // 47.5 ADC cycles of sampling (SMP = 100) for the four channels 6..9 (SMPR1, 3 bits each).
  adc.SMPR1 =
      (4U << (3U * kAdcChTension)) | (4U << (3U * kAdcChImon)) | (4U << (3U * kAdcChTemp)) | (4U << (3U * kAdcChVbus));
  // JSQR: JL = 3 (four conversions), JEXTEN = 00 (software trigger), JSQ1..4 at bits 9/15/21/27.
  adc.JSQR = 3U | (static_cast<std::uint32_t>(kAdcChTension) << 9U) | (static_cast<std::uint32_t>(kAdcChImon) << 15U) |
             (static_cast<std::uint32_t>(kAdcChTemp) << 21U) | (static_cast<std::uint32_t>(kAdcChVbus) << 27U);
  adc.CR |= reg::kAdcCrJadstart;
  // Prime the cache: the self-test reads the supply before the first control period.
  if (!wait_cycles([&adc] { return (adc.ISR & reg::kAdcIsrJeos) != 0U; }, kSysclkHz / 10000U)) {
    return false;
  }
  return take();
}

bool AnalogFrontEnd::take() {
  auto& adc = reg::at<reg::Adc>(reg::kAdc1);
  if ((adc.ISR & reg::kAdcIsrJeos) == 0U) {
    return false;
  }
  tension_ = static_cast<std::uint16_t>(adc.JDR[0] & 0xFFFFU);
  imon_ = static_cast<std::uint16_t>(adc.JDR[1] & 0xFFFFU);
  temp_ = static_cast<std::uint16_t>(adc.JDR[2] & 0xFFFFU);
  vbus_ = static_cast<std::uint16_t>(adc.JDR[3] & 0xFFFFU);
  adc.ISR = reg::kAdcIsrJeos;
  adc.CR |= reg::kAdcCrJadstart;
  return true;
}

bool AnalogFrontEnd::read_counts(std::uint16_t& counts) {
  const bool fresh = take();
  counts = tension_;
  return fresh;
}

// ---- MotorDrive ----
void MotorDrive::init() {
  gpio_output(kPinBrake, false);
  gpio_output(kPinEnable, false);
  gpio_input_pulldown(kPinFault);
  auto& rcc = reg::at<reg::Rcc>(reg::kRcc);
  rcc.APB2ENR |= reg::kApb2Tim1;
  (void)rcc.APB2ENR;
  auto& t = reg::at<reg::Tim>(reg::kTim1);
  t.CR1 = 0U;
  t.PSC = 0U;
  t.ARR = kPwmArr;
  t.CCR1 = (kPwmArr + 1U) / 2U;
  t.CCMR1 = reg::kTimCcmr1Oc1mPwm1 | reg::kTimCcmr1Oc1pe;  // preload: a new duty starts at a period edge
  t.CCER = reg::kTimCcerCc1e;
  t.BDTR = reg::kTimBdtrMoe;  // an advanced timer drives no output without MOE
  t.EGR = reg::kTimEgrUg;
  t.CR1 = reg::kTimCr1Arpe | reg::kTimCr1Cen;
  gpio_alternate(kPinCurrentPwm, false);
}

void MotorDrive::set_current_A(float current_A) {
  const float a = enabled_ ? clampf(current_A, -kPeakCurrentA, kPeakCurrentA) : 0.0F;
  // 10 % .. 90 % duty spans -peak .. +peak.
  const float duty = 0.5F + 0.4F * (a / kPeakCurrentA);
  const float ccr = duty * static_cast<float>(kPwmArr + 1U);
  reg::at<reg::Tim>(reg::kTim1).CCR1 = static_cast<std::uint32_t>(clampf(ccr, 0.0F, static_cast<float>(kPwmArr)));
}

void MotorDrive::enable(bool on) {
  enabled_ = on;
  gpio_write(kPinEnable, on);
  if (!on) {
    reg::at<reg::Tim>(reg::kTim1).CCR1 = (kPwmArr + 1U) / 2U;
  }
}

bool MotorDrive::fault() {
  return !gpio_read(kPinFault);  // the drive holds "ready" high; low or a cut wire (pull-down) is a fault
}

void MotorDrive::brake(bool engaged) {
  gpio_write(kPinBrake, !engaged);  // coil powered releases the spring brake
}

float MotorDrive::measured_current_A() {
  return (static_cast<float>(analog_.imon_counts()) - kImonZeroCounts) * kImonAPerCount;
}

float MotorDrive::temperature_C() {
  return static_cast<float>(analog_.temp_counts()) * kTempCPerCount;
}

float MotorDrive::bus_voltage_V() {
  return static_cast<float>(analog_.vbus_counts()) * kVbusVPerCount;
}

// ---- IWDG ----
bool IndependentWatchdog::start() {
  auto& w = reg::at<reg::Iwdg>(reg::kIwdg);
  w.KR = reg::kIwdgStart;  // starts the LSI and the counter; cannot be stopped afterwards
  w.KR = reg::kIwdgUnlock;
  w.PR = kIwdgPrescalerCode;
  w.RLR = kIwdgReload;
  // PVU/RVU clear once the LSI domain took the values (a few LSI periods: ~200 us).
  const bool ok = wait_cycles([&w] { return (w.SR & 7U) == 0U; }, kSysclkHz / 100U);
  w.KR = reg::kIwdgReload;
  return ok;
}

void IndependentWatchdog::kick() {
  reg::at<reg::Iwdg>(reg::kIwdg).KR = reg::kIwdgReload;
}

// ---- FlashStorage ----
bool FlashStorage::read(std::size_t offset, std::uint8_t* data, std::size_t len) {
  if ((offset > kParamSize) || (len > (kParamSize - offset))) {
    return false;
  }
  const auto* src = reinterpret_cast<const volatile std::uint8_t*>(kParamBase + offset);
  for (std::size_t i = 0U; i < len; ++i) {
    data[i] = src[i];
  }
  return true;
}

bool FlashStorage::wait_idle(std::uint32_t timeout_us) {
  auto& f = reg::at<reg::Flash>(reg::kFlash);
  const std::uint32_t t0 = clock_.now_us();
  while ((f.SR & reg::kFlashSrBsy) != 0U) {
    if (static_cast<std::uint32_t>(clock_.now_us() - t0) > timeout_us) {
      return false;
    }
  }
  const bool ok = (f.SR & reg::kFlashSrErrors) == 0U;
  f.SR = reg::kFlashSrErrors | reg::kFlashSrEop;  // write-1-to-clear
  return ok;
}

bool FlashStorage::erase_page(std::uint32_t addr) {
  auto& f = reg::at<reg::Flash>(reg::kFlash);
  const std::uint32_t page = (addr - kFlashBank2) / kFlashPageSize;
  f.CR = reg::kFlashCrPer | reg::kFlashCrBker | (page << reg::kFlashCrPnbShift);
  f.CR |= reg::kFlashCrStrt;
  const bool ok = wait_idle(40000U);  // datasheet: page erase 22 ms typical
  f.CR = 0U;
  return ok;
}

bool FlashStorage::program_dword(std::uint32_t addr, std::uint32_t lo, std::uint32_t hi) {
  auto& f = reg::at<reg::Flash>(reg::kFlash);
  f.CR = reg::kFlashCrPg;
  reg::word(addr) = lo;  // RM0440 5.3.7: two words, the first at the double-word's address
  reg::word(addr + 4U) = hi;
  const bool ok = wait_idle(1000U);  // 82 us typical
  f.CR = 0U;
  return ok;
}

bool FlashStorage::write(std::size_t offset, const std::uint8_t* data, std::size_t len) {
  if ((offset > kParamSize) || (len > (kParamSize - offset)) || ((offset % 8U) != 0U)) {
    return false;
  }
  auto& f = reg::at<reg::Flash>(reg::kFlash);
  if (!wait_idle(40000U)) {
    return false;
  }
  f.KEYR = reg::kFlashKey1;
  f.KEYR = reg::kFlashKey2;
  bool ok = (f.CR & reg::kFlashCrLock) == 0U;
  const auto base = static_cast<std::uint32_t>(kParamBase + offset);
  const auto words = static_cast<std::uint32_t>((len + 7U) / 8U) * 2U;
  bool blank = true;
  for (std::uint32_t i = 0U; i < words; ++i) {
    blank = blank && (reg::word(base + 4U * i) == 0xFFFFFFFFU);
  }
  if (ok && !blank) {
    const std::uint32_t first = (base - kParamBase) / kFlashPageSize;
    const std::uint32_t last = (base + 4U * words - 1U - kParamBase) / kFlashPageSize;
    for (std::uint32_t p = first; ok && (p <= last); ++p) {
      ok = erase_page(kParamBase + p * kFlashPageSize);
    }
  }
  for (std::uint32_t dw = 0U; ok && (dw < (words / 2U)); ++dw) {
    std::uint32_t w[2] = {0xFFFFFFFFU, 0xFFFFFFFFU};
    for (std::uint32_t b = 0U; b < 8U; ++b) {
      const std::size_t i = 8U * dw + b;
      if (i < len) {
        const std::uint32_t shift = 8U * (b % 4U);
        w[b / 4U] = (w[b / 4U] & ~(0xFFU << shift)) | (static_cast<std::uint32_t>(data[i]) << shift);
      }
    }
    ok = program_dword(base + 8U * dw, w[0], w[1]);
  }
  f.CR = reg::kFlashCrLock;
  // Read back: a flash that took the write but holds other bytes is a failed write.
  const auto* p = reinterpret_cast<const volatile std::uint8_t*>(base);
  for (std::size_t i = 0U; ok && (i < len); ++i) {
    ok = p[i] == data[i];
  }
  return ok;
}

// ---- ResetCauseInfo ----
void ResetCauseInfo::capture() {
  auto& rcc = reg::at<reg::Rcc>(reg::kRcc);
  const std::uint32_t csr = rcc.CSR;
  // Order matters: an internal reset also pulses NRST (PINRSTF), and power-on sets BORRSTF.
  if ((csr & (reg::kCsrIwdgrstf | reg::kCsrWwdgrstf)) != 0U) {
    cause_ = fw::hal::ResetCause::kWatchdog;
  } else if ((csr & reg::kCsrSftrstf) != 0U) {
    cause_ = fw::hal::ResetCause::kSoftware;
  } else if ((csr & reg::kCsrBorrstf) != 0U) {
    cause_ = fw::hal::ResetCause::kPowerOn;  // POR and BOR share the flag on the G4
  } else if ((csr & reg::kCsrPinrstf) != 0U) {
    cause_ = fw::hal::ResetCause::kPin;
  } else {
    cause_ = fw::hal::ResetCause::kUnknown;
  }
  rcc.CSR = csr | reg::kCsrRmvf;
}

void ResetCauseInfo::request_reset() {
  force_safe_outputs();
  __asm volatile("dsb" ::: "memory");
  reg::at<reg::Scb>(reg::kScb).AIRCR = reg::kAircrVectKey | reg::kAircrSysResetReq;
  __asm volatile("dsb" ::: "memory");
  for (std::uint32_t i = 0U; i < 1000000U; ++i) {
    __asm volatile("nop");  // the reset takes a few cycles to assert
  }
}

// ---- EStopPin ----
void EStopPin::init() {
  gpio_input_pulldown(kPinEStop);
}

bool EStopPin::asserted() {
  return !gpio_read(kPinEStop);  // the closed STO chain holds it high; open or cut reads low
}

}  // namespace cdli::board::stm32g474
