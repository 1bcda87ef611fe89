// SPDX-License-Identifier: Apache-2.0
#pragma once
// Register definitions for the STM32G474 peripherals this board uses, written from RM0440
// (rev. 8) and the facts of the CMSIS device header stm32g474xx.h (base addresses, register
// order). No vendor file is used. Every block is a struct of volatile words whose offsets are
// pinned with static_asserts against the RM0440 register maps, so a missing pad is a compile
// error rather than a write to the wrong register. Only the bits the drivers use are named.

#include <cstddef>
#include <cstdint>

namespace cdli::board::stm32g474::reg {

using R = volatile std::uint32_t;

// ---- Cortex-M4 core (ARMv7-M ARM, Cortex-M4 TRM) ----
struct Scb {
  R CPUID, ICSR, VTOR, AIRCR, SCR, CCR, SHPR[3], SHCSR, CFSR, HFSR, DFSR, MMFAR, BFAR, AFSR;
};
static_assert(offsetof(Scb, AIRCR) == 0x0CU && offsetof(Scb, CFSR) == 0x28U && offsetof(Scb, AFSR) == 0x3CU);
inline constexpr std::uintptr_t kScb = 0xE000ED00U;
inline constexpr std::uintptr_t kCpacr = 0xE000ED88U;  // CP10/CP11 full access: bits 23:20 = 0b1111
inline constexpr std::uintptr_t kFpccr = 0xE000EF34U;  // ASPEN bit 31, LSPEN bit 30 (lazy FP stacking)
inline constexpr std::uint32_t kAircrVectKey = 0x05FAU << 16U;
inline constexpr std::uint32_t kAircrSysResetReq = 1U << 2U;
inline constexpr std::uint32_t kScbCcrStkAlign = 1U << 9U;  // 8-byte aligned exception frames
inline constexpr std::uint32_t kScbCcrDiv0Trp = 1U << 4U;

struct Dwt {
  R CTRL, CYCCNT;
};
inline constexpr std::uintptr_t kDwt = 0xE0001000U;
inline constexpr std::uintptr_t kDemcr = 0xE000EDFCU;  // CoreDebug DEMCR: TRCENA bit 24
inline constexpr std::uint32_t kDemcrTrcena = 1U << 24U;
inline constexpr std::uint32_t kDwtCtrlCyccntena = 1U << 0U;

// ---- RCC (RM0440 7.4.x), base 0x40021000 ----
struct Rcc {
  R CR, ICSCR, CFGR, PLLCFGR, rsv0[2], CIER, CIFR, CICR, rsv1, AHB1RSTR, AHB2RSTR, AHB3RSTR, rsv2, APB1RSTR1, APB1RSTR2,
      APB2RSTR, rsv3, AHB1ENR, AHB2ENR, AHB3ENR, rsv4, APB1ENR1, APB1ENR2, APB2ENR, rsv5, AHB1SMENR, AHB2SMENR,
      AHB3SMENR, rsv6, APB1SMENR1, APB1SMENR2, APB2SMENR, rsv7, CCIPR, rsv8, BDCR, CSR, CRRCR, CCIPR2;
};
static_assert(offsetof(Rcc, PLLCFGR) == 0x0CU && offsetof(Rcc, AHB2ENR) == 0x4CU && offsetof(Rcc, APB1ENR1) == 0x58U &&
              offsetof(Rcc, APB2ENR) == 0x60U && offsetof(Rcc, CCIPR) == 0x88U && offsetof(Rcc, CSR) == 0x94U &&
              offsetof(Rcc, CCIPR2) == 0x9CU);
inline constexpr std::uintptr_t kRcc = 0x40021000U;
// RCC_CR
inline constexpr std::uint32_t kRccCrHsion = 1U << 8U;
inline constexpr std::uint32_t kRccCrHserdy = 1U << 17U;
inline constexpr std::uint32_t kRccCrHseon = 1U << 16U;
inline constexpr std::uint32_t kRccCrPllon = 1U << 24U;
inline constexpr std::uint32_t kRccCrPllrdy = 1U << 25U;
// RCC_CFGR: SW[1:0], SWS[3:2] (11 = PLL), HPRE[7:4] (1000 = /2), PPRE1[10:8], PPRE2[13:11]
inline constexpr std::uint32_t kRccCfgrSwMask = 3U << 0U;
inline constexpr std::uint32_t kRccCfgrSwPll = 3U << 0U;
inline constexpr std::uint32_t kRccCfgrSwsMask = 3U << 2U;
inline constexpr std::uint32_t kRccCfgrSwsPll = 3U << 2U;
inline constexpr std::uint32_t kRccCfgrHpreMask = 0xFU << 4U;
inline constexpr std::uint32_t kRccCfgrHpreDiv2 = 0x8U << 4U;
inline constexpr std::uint32_t kRccCfgrPpre1Mask = 7U << 8U;
inline constexpr std::uint32_t kRccCfgrPpre2Mask = 7U << 11U;
// RCC_PLLCFGR: PLLSRC[1:0] (11 = HSE), PLLM[7:4] (= M-1), PLLN[14:8], PLLPEN 16, PLLQEN 20,
// PLLQ[22:21] (00 = /2), PLLREN 24, PLLR[26:25] (00 = /2)
inline constexpr std::uint32_t kPllSrcHse = 3U << 0U;
inline constexpr std::uint32_t kPllmShift = 4U;
inline constexpr std::uint32_t kPllnShift = 8U;
inline constexpr std::uint32_t kPllQen = 1U << 20U;
inline constexpr std::uint32_t kPllQShift = 21U;
inline constexpr std::uint32_t kPllRen = 1U << 24U;
inline constexpr std::uint32_t kPllRShift = 25U;
// Clock enables
inline constexpr std::uint32_t kAhb2GpioA = 1U << 0U;
inline constexpr std::uint32_t kAhb2GpioB = 1U << 1U;
inline constexpr std::uint32_t kAhb2GpioC = 1U << 2U;
inline constexpr std::uint32_t kAhb2Adc12 = 1U << 13U;
inline constexpr std::uint32_t kApb1Tim2 = 1U << 0U;
inline constexpr std::uint32_t kApb1Tim5 = 1U << 3U;
inline constexpr std::uint32_t kApb1Fdcan = 1U << 25U;
inline constexpr std::uint32_t kApb1Pwr = 1U << 28U;
inline constexpr std::uint32_t kApb2Syscfg = 1U << 0U;
inline constexpr std::uint32_t kApb2Tim1 = 1U << 11U;
// RCC_CCIPR: FDCANSEL[25:24] (10 = PCLK1), ADC12SEL[29:28]
inline constexpr std::uint32_t kCcipFdcanMask = 3U << 24U;
inline constexpr std::uint32_t kCcipFdcanPclk1 = 2U << 24U;
// RCC_CSR reset flags
inline constexpr std::uint32_t kCsrRmvf = 1U << 23U;
inline constexpr std::uint32_t kCsrOblrstf = 1U << 25U;
inline constexpr std::uint32_t kCsrPinrstf = 1U << 26U;
inline constexpr std::uint32_t kCsrBorrstf = 1U << 27U;
inline constexpr std::uint32_t kCsrSftrstf = 1U << 28U;
inline constexpr std::uint32_t kCsrIwdgrstf = 1U << 29U;
inline constexpr std::uint32_t kCsrWwdgrstf = 1U << 30U;

// ---- PWR (RM0440 6.4), base 0x40007000 ----
struct Pwr {
  R CR1, CR2, CR3, CR4, SR1, SR2, SCR, rsv0, PUCRA, PDCRA, PUCRB, PDCRB, PUCRC, PDCRC, PUCRD, PDCRD, PUCRE, PDCRE,
      PUCRF, PDCRF, PUCRG, PDCRG, rsv1[10], CR5;
};
static_assert(offsetof(Pwr, SR2) == 0x14U && offsetof(Pwr, PUCRA) == 0x20U && offsetof(Pwr, CR5) == 0x80U);
inline constexpr std::uintptr_t kPwr = 0x40007000U;
inline constexpr std::uint32_t kPwrCr1VosMask = 3U << 9U;
inline constexpr std::uint32_t kPwrCr1VosRange1 = 1U << 9U;
inline constexpr std::uint32_t kPwrSr2Vosf = 1U << 10U;   // regulator still changing voltage
inline constexpr std::uint32_t kPwrCr5R1mode = 1U << 8U;  // 0 = range 1 BOOST (needed above 150 MHz)

// ---- FLASH (RM0440 5.7), base 0x40022000 ----
struct Flash {
  R ACR, PDKEYR, KEYR, OPTKEYR, SR, CR, ECCR, rsv0, OPTR;
};
static_assert(offsetof(Flash, SR) == 0x10U && offsetof(Flash, CR) == 0x14U && offsetof(Flash, OPTR) == 0x20U);
inline constexpr std::uintptr_t kFlash = 0x40022000U;
inline constexpr std::uint32_t kAcrLatencyMask = 0xFU << 0U;
inline constexpr std::uint32_t kAcrPrften = 1U << 8U;
inline constexpr std::uint32_t kAcrIcen = 1U << 9U;
inline constexpr std::uint32_t kAcrDcen = 1U << 10U;
inline constexpr std::uint32_t kFlashKey1 = 0x45670123U;
inline constexpr std::uint32_t kFlashKey2 = 0xCDEF89ABU;
inline constexpr std::uint32_t kFlashSrEop = 1U << 0U;
inline constexpr std::uint32_t kFlashSrErrors =
    0xC3FAU;  // OPERR PROGERR WRPERR PGAERR SIZERR PGSERR MISERR FASTERR RDERR OPTVERR
inline constexpr std::uint32_t kFlashSrBsy = 1U << 16U;
inline constexpr std::uint32_t kFlashCrPg = 1U << 0U;
inline constexpr std::uint32_t kFlashCrPer = 1U << 1U;
inline constexpr std::uint32_t kFlashCrPnbShift = 3U;  // PNB[9:3]: page within the bank
inline constexpr std::uint32_t kFlashCrBker = 1U << 11U;
inline constexpr std::uint32_t kFlashCrStrt = 1U << 16U;
inline constexpr std::uint32_t kFlashCrLock = 1U << 31U;

// ---- GPIO (RM0440 9.4), GPIOA 0x48000000, +0x400 per port ----
struct Gpio {
  R MODER, OTYPER, OSPEEDR, PUPDR, IDR, ODR, BSRR, LCKR, AFR[2], BRR;
};
static_assert(offsetof(Gpio, BSRR) == 0x18U && offsetof(Gpio, AFR) == 0x20U && offsetof(Gpio, BRR) == 0x28U);
inline constexpr std::uintptr_t kGpioA = 0x48000000U;
inline constexpr std::uintptr_t kGpioB = 0x48000400U;
inline constexpr std::uintptr_t kGpioC = 0x48000800U;

// ---- Timers (RM0440 28.6 TIM1, 29.5 TIM2/3/4/5): one layout for the registers used ----
struct Tim {
  R CR1, CR2, SMCR, DIER, SR, EGR, CCMR1, CCMR2, CCER, CNT, PSC, ARR, RCR, CCR1, CCR2, CCR3, CCR4, BDTR;
};
static_assert(offsetof(Tim, CCMR1) == 0x18U && offsetof(Tim, CNT) == 0x24U && offsetof(Tim, CCR1) == 0x34U &&
              offsetof(Tim, BDTR) == 0x44U);
inline constexpr std::uintptr_t kTim1 = 0x40012C00U;
inline constexpr std::uintptr_t kTim2 = 0x40000000U;  // 32-bit counter
inline constexpr std::uintptr_t kTim5 = 0x40000C00U;  // 32-bit counter
inline constexpr std::uint32_t kTimCr1Cen = 1U << 0U;
inline constexpr std::uint32_t kTimCr1Arpe = 1U << 7U;
inline constexpr std::uint32_t kTimEgrUg = 1U << 0U;
inline constexpr std::uint32_t kTimSmcrEncoder3 = 3U << 0U;  // SMS = 0011: count on TI1 and TI2 edges (x4)
inline constexpr std::uint32_t kTimCcmr1Cc1sTi1 = 1U << 0U;
inline constexpr std::uint32_t kTimCcmr1Cc2sTi2 = 1U << 8U;
inline constexpr std::uint32_t kTimCcmr1Ic1fShift = 4U;
inline constexpr std::uint32_t kTimCcmr1Ic2fShift = 12U;
inline constexpr std::uint32_t kTimCcmr1Oc1pe = 1U << 3U;
inline constexpr std::uint32_t kTimCcmr1Oc1mPwm1 = 6U << 4U;  // OC1M = 0110: PWM mode 1
inline constexpr std::uint32_t kTimCcerCc1e = 1U << 0U;
inline constexpr std::uint32_t kTimCcerCc2e = 1U << 4U;
inline constexpr std::uint32_t kTimBdtrMoe = 1U << 15U;

// ---- ADC (RM0440 21.7), ADC1 0x50000000, ADC1/2 common 0x50000300 ----
struct Adc {
  R ISR, IER, CR, CFGR, CFGR2, SMPR1, SMPR2, rsv0, TR1, TR2, TR3, rsv1, SQR1, SQR2, SQR3, SQR4, DR, rsv2[2], JSQR,
      rsv3[4], OFR[4], rsv4[4], JDR[4];
};
static_assert(offsetof(Adc, SMPR1) == 0x14U && offsetof(Adc, SQR1) == 0x30U && offsetof(Adc, DR) == 0x40U &&
              offsetof(Adc, JSQR) == 0x4CU && offsetof(Adc, OFR) == 0x60U && offsetof(Adc, JDR) == 0x80U);
struct AdcCommon {
  R CSR, rsv0, CCR, CDR;
};
inline constexpr std::uintptr_t kAdc1 = 0x50000000U;
inline constexpr std::uintptr_t kAdc12Common = 0x50000300U;
inline constexpr std::uint32_t kAdcIsrAdrdy = 1U << 0U;
inline constexpr std::uint32_t kAdcIsrJeos = 1U << 6U;
inline constexpr std::uint32_t kAdcCrAden = 1U << 0U;
inline constexpr std::uint32_t kAdcCrJadstart = 1U << 3U;
inline constexpr std::uint32_t kAdcCrAdvregen = 1U << 28U;
inline constexpr std::uint32_t kAdcCrDeeppwd = 1U << 29U;
inline constexpr std::uint32_t kAdcCrAdcal = 1U << 31U;
inline constexpr std::uint32_t kAdcCcrCkmodeHclkDiv4 = 3U << 16U;  // synchronous clock HCLK/4 = 42.5 MHz

// ---- FDCAN (RM0440 44.4), FDCAN1 0x40006400, message RAM (SRAMCAN) 0x4000A400 ----
struct Fdcan {
  R CREL, ENDN, rsv0, DBTP, TEST, RWD, CCCR, NBTP, TSCC, TSCV, TOCC, TOCV, rsv1[4], ECR, PSR, TDCR, rsv2, IR, IE, ILS,
      ILE, rsv3[8], RXGFC, XIDAM, HPMS, rsv4, RXF0S, RXF0A, RXF1S, RXF1A, rsv5[8], TXBC, TXFQS, TXBRP, TXBAR, TXBCR,
      TXBTO, TXBCF, TXBTIE, TXBCIE, TXEFS, TXEFA;
};
static_assert(offsetof(Fdcan, DBTP) == 0x0CU && offsetof(Fdcan, CCCR) == 0x18U && offsetof(Fdcan, NBTP) == 0x1CU &&
              offsetof(Fdcan, ECR) == 0x40U && offsetof(Fdcan, PSR) == 0x44U && offsetof(Fdcan, TDCR) == 0x48U &&
              offsetof(Fdcan, IR) == 0x50U && offsetof(Fdcan, RXGFC) == 0x80U && offsetof(Fdcan, RXF0S) == 0x90U &&
              offsetof(Fdcan, RXF0A) == 0x94U && offsetof(Fdcan, TXBC) == 0xC0U && offsetof(Fdcan, TXFQS) == 0xC4U &&
              offsetof(Fdcan, TXBAR) == 0xCCU && offsetof(Fdcan, TXEFA) == 0xE8U);
inline constexpr std::uintptr_t kFdcan1 = 0x40006400U;
inline constexpr std::uintptr_t kSramCan = 0x4000A400U;
inline constexpr std::uint32_t kSramCanPerInstance = 0x350U;  // FDCAN1 at +0, FDCAN2 +0x350, FDCAN3 +0x6A0
// CCCR
inline constexpr std::uint32_t kCccrInit = 1U << 0U;
inline constexpr std::uint32_t kCccrCce = 1U << 1U;
inline constexpr std::uint32_t kCccrMon = 1U << 5U;
inline constexpr std::uint32_t kCccrDar = 1U << 6U;
inline constexpr std::uint32_t kCccrTest = 1U << 7U;
inline constexpr std::uint32_t kCccrFdoe = 1U << 8U;
inline constexpr std::uint32_t kCccrBrse = 1U << 9U;
inline constexpr std::uint32_t kCccrPxhd = 1U << 12U;
// TEST
inline constexpr std::uint32_t kTestLbck = 1U << 4U;
// NBTP: NSJW[31:25], NBRP[24:16], NTSEG1[15:8], NTSEG2[6:0], all "value - 1"
// DBTP: TDC bit 23, DBRP[20:16], DTSEG1[12:8], DTSEG2[7:4], DSJW[3:0], all "value - 1"
inline constexpr std::uint32_t kDbtpTdc = 1U << 23U;
// PSR
inline constexpr std::uint32_t kPsrEp = 1U << 5U;
inline constexpr std::uint32_t kPsrEw = 1U << 6U;
inline constexpr std::uint32_t kPsrBo = 1U << 7U;
// IR
inline constexpr std::uint32_t kIrRf0l = 1U << 2U;
inline constexpr std::uint32_t kIrEp = 1U << 17U;
inline constexpr std::uint32_t kIrBo = 1U << 19U;
// RXGFC: LSE[27:24], LSS[20:16], F0OM 9, F1OM 8, ANFS[5:4], ANFE[3:2], RRFS 1, RRFE 0
inline constexpr std::uint32_t kRxgfcLssShift = 16U;
inline constexpr std::uint32_t kRxgfcAnfsReject = 2U << 4U;
inline constexpr std::uint32_t kRxgfcAnfeReject = 2U << 2U;
inline constexpr std::uint32_t kRxgfcRrfs = 1U << 1U;
inline constexpr std::uint32_t kRxgfcRrfe = 1U << 0U;
// RXF0S: F0FL[3:0], F0GI[9:8], F0F 24, RF0L 25
inline constexpr std::uint32_t kRxf0sFillMask = 0xFU;
inline constexpr std::uint32_t kRxf0sGetShift = 8U;
// TXFQS: TFFL[2:0], TFQPI[17:16], TFQF 21
inline constexpr std::uint32_t kTxfqsPutShift = 16U;
inline constexpr std::uint32_t kTxfqsFull = 1U << 21U;

// The fixed message-RAM layout of the G4 FDCAN (RM0440 44.3.3, "Message RAM"), in words from the
// instance's base: 28 standard filters (1 word), 8 extended filters (2), Rx FIFO 0 and 1 with
// 3 elements of 18 words, a Tx event FIFO of 3 x 2 words and 3 Tx buffers of 18 words.
inline constexpr std::uint32_t kMramStdFilterWords = 0U;
inline constexpr std::uint32_t kMramStdFilters = 28U;
inline constexpr std::uint32_t kMramExtFilterWords = 28U;
inline constexpr std::uint32_t kMramRxFifo0Words = 28U + 16U;
inline constexpr std::uint32_t kMramRxFifo1Words = kMramRxFifo0Words + 3U * 18U;
inline constexpr std::uint32_t kMramTxEventWords = kMramRxFifo1Words + 3U * 18U;
inline constexpr std::uint32_t kMramTxBufWords = kMramTxEventWords + 3U * 2U;
inline constexpr std::uint32_t kMramElementWords = 18U;  // 2 header words + 64 data bytes
inline constexpr std::uint32_t kMramFifoElements = 3U;
static_assert((kMramTxBufWords + 3U * kMramElementWords) * 4U == kSramCanPerInstance, "RM0440 message RAM layout");
// Standard filter element: SFT[31:30] (10 = classic filter/mask), SFEC[29:27] (001 = store in
// Rx FIFO 0), SFID1[26:16] = ID, SFID2[10:0] = mask.
inline constexpr std::uint32_t kSfeClassic = 2U << 30U;
inline constexpr std::uint32_t kSfeToFifo0 = 1U << 27U;
// Rx/Tx element header: word 0 ESI 31, XTD 30, RTR 29, standard ID in [28:18];
// word 1 FDF 21, BRS 20, DLC[19:16] (Rx also FIDX[30:24], ANMF 31; Tx EFC 23, MM[31:24]).
inline constexpr std::uint32_t kElemEsi = 1U << 31U;
inline constexpr std::uint32_t kElemXtd = 1U << 30U;
inline constexpr std::uint32_t kElemRtr = 1U << 29U;
inline constexpr std::uint32_t kElemStdIdShift = 18U;
inline constexpr std::uint32_t kElemFdf = 1U << 21U;
inline constexpr std::uint32_t kElemBrs = 1U << 20U;
inline constexpr std::uint32_t kElemDlcShift = 16U;

// ---- IWDG (RM0440 41.4), base 0x40003000, clocked by the 32 kHz LSI ----
struct Iwdg {
  R KR, PR, RLR, SR, WINR;
};
inline constexpr std::uintptr_t kIwdg = 0x40003000U;
inline constexpr std::uint32_t kIwdgStart = 0xCCCCU;
inline constexpr std::uint32_t kIwdgUnlock = 0x5555U;
inline constexpr std::uint32_t kIwdgReload = 0xAAAAU;

// ---- SysTick (ARMv7-M), used by the QEMU benchmark as the icount-driven timer ----
struct SysTick {
  R CSR, RVR, CVR, CALIB;
};
inline constexpr std::uintptr_t kSysTick = 0xE000E010U;

template <typename T>
inline T& at(std::uintptr_t addr) {
  return *reinterpret_cast<T*>(addr);  // NOLINT(performance-no-int-to-ptr): memory-mapped registers
}
inline R& word(std::uintptr_t addr) {
  return *reinterpret_cast<R*>(addr);  // NOLINT(performance-no-int-to-ptr)
}

}  // namespace cdli::board::stm32g474::reg
