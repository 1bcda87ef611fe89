// SPDX-License-Identifier: Apache-2.0
#include "semihosting.hpp"

#include <cmath>

namespace cdli::board::qemu_m4 {

namespace {

constexpr std::uint32_t kSysWrite0 = 0x04U;
constexpr std::uint32_t kSysClock = 0x10U;
constexpr std::uint32_t kSysExitExtended = 0x20U;
constexpr std::uint32_t kAdpStoppedApplicationExit = 0x20026U;

std::uint32_t call(std::uint32_t op, const void* arg) {
  // Thumb semihosting trap: BKPT 0xAB with the operation in r0 and the argument in r1.
  register std::uint32_t r0 __asm("r0") = op;
  register const void* r1 __asm("r1") = arg;
  __asm volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

}  // namespace

void write(const char* s) {
  (void)call(kSysWrite0, s);
}

void write_u32(std::uint32_t v) {
  char buf[12];
  int i = 11;
  buf[i] = '\0';
  do {
    buf[--i] = static_cast<char>('0' + static_cast<int>(v % 10U));
    v /= 10U;
  } while ((v != 0U) && (i > 0));
  write(&buf[i]);
}

void write_i64(std::int64_t v) {
  char buf[24];
  int i = 23;
  buf[i] = '\0';
  const bool neg = v < 0;
  auto u = neg ? (0U - static_cast<std::uint64_t>(v)) : static_cast<std::uint64_t>(v);
  do {
    buf[--i] = static_cast<char>('0' + static_cast<int>(u % 10U));
    u /= 10U;
  } while ((u != 0U) && (i > 1));
  if (neg) {
    buf[--i] = '-';
  }
  write(&buf[i]);
}

void write_double(double v, int digits) {
  if (std::isnan(v)) {
    write("nan");
    return;
  }
  if (std::isinf(v)) {
    write((v < 0.0) ? "-inf" : "inf");
    return;
  }
  char buf[40];
  int n = 0;
  if (v < 0.0) {
    buf[n++] = '-';
    v = -v;
  }
  if (v == 0.0) {
    buf[n++] = '0';
    buf[n] = '\0';
    write(buf);
    return;
  }
  if (digits < 1) digits = 1;
  if (digits > 15) digits = 15;
  int exp10 = static_cast<int>(std::floor(std::log10(v)));
  double scaled = v / std::pow(10.0, exp10 - (digits - 1));
  auto mant = static_cast<std::uint64_t>(std::llround(scaled));
  if (mant >= static_cast<std::uint64_t>(std::llround(std::pow(10.0, digits)))) {
    mant /= 10U;
    ++exp10;
  }
  char d[16];
  for (int i = digits - 1; i >= 0; --i) {
    d[i] = static_cast<char>('0' + static_cast<int>(mant % 10U));
    mant /= 10U;
  }
  int last = digits - 1;  // %g drops trailing zeros
  while ((last > 0) && (d[last] == '0')) --last;
  if ((exp10 >= -4) && (exp10 < digits)) {
    if (exp10 < 0) {
      buf[n++] = '0';
      buf[n++] = '.';
      for (int z = -1; z > exp10; --z) buf[n++] = '0';
      for (int i = 0; i <= last; ++i) buf[n++] = d[i];
    } else {
      for (int i = 0; i <= exp10; ++i) buf[n++] = d[i];
      if (last > exp10) {
        buf[n++] = '.';
        for (int i = exp10 + 1; i <= last; ++i) buf[n++] = d[i];
      }
    }
    buf[n] = '\0';
    write(buf);
    return;
  }
  buf[n++] = d[0];
  if (last > 0) {
    buf[n++] = '.';
    for (int i = 1; i <= last; ++i) buf[n++] = d[i];
  }
  buf[n++] = 'e';
  buf[n] = '\0';
  write(buf);
  write_i64(exp10);
}

std::uint32_t clock_cs() {
  return call(kSysClock, nullptr);
}

void exit(std::uint32_t status) {
  const std::uint32_t block[2] = {kAdpStoppedApplicationExit, status};
  (void)call(kSysExitExtended, block);
  for (;;) {
    __asm volatile("bkpt 0x00");  // not under semihosting: stop here
  }
}

}  // namespace cdli::board::qemu_m4
