// SPDX-License-Identifier: Apache-2.0
// The reel benchmark on Cortex-M4F under QEMU: one ReelController on the fake HAL with the reel
// board's facts (5 kHz), driven through boot, arming, homing and tracking by real protocol
// frames; then it counts guest instructions per tension-control step and per fast tick, and
// reports the painted-stack high-water mark of the whole run.
//
// Counting: QEMU runs with -icount shift=N, so virtual time advances 2^N ns per instruction and
// the SysTick (25 MHz processor clock on mps2-an386) is driven by it. The ratio of ticks to
// instructions is calibrated on a block of exactly 10000 NOPs, so the figures do not depend on N
// or on the timer's frequency. Output lines "BENCH <key> <value>" are parsed by
// scripts/firmware/bench-m4.sh.
#include <cstdint>

#include "board.hpp"
#include "cdli/protocol/protocol.hpp"
#include "core/reel_controller.hpp"
#include "fake_hal.hpp"
#include "regs.hpp"
#include "runtime.hpp"
#include "semihosting.hpp"

using namespace cdli;
using namespace cdli::fw;
using namespace cdli::protocol;

namespace {

namespace sh = cdli::board::qemu_m4;
namespace reg = cdli::board::stm32g474::reg;

constexpr std::uint16_t kBridgeEpoch = 0x1B1BU;
constexpr std::uint16_t kCliEpoch = 0x0C0CU;
constexpr std::uint8_t kNode = 2U;

// ---- the instruction counter ----
void systick_start() {
  auto& st = reg::at<reg::SysTick>(reg::kSysTick);
  st.CSR = 0U;
  st.RVR = 0x00FFFFFFU;
  st.CVR = 0U;
  st.CSR = (1U << 2U) | 1U;  // CLKSOURCE = processor clock, ENABLE; no interrupt
}

inline std::uint32_t ticks_now() {
  return reg::at<reg::SysTick>(reg::kSysTick).CVR;
}

inline std::uint32_t ticks_since(std::uint32_t start) {
  return (start - ticks_now()) & 0x00FFFFFFU;  // a down-counter, 24 bits
}

__attribute__((noinline)) void nop_block() {
  __asm volatile(".rept 10000\n nop\n .endr" ::: "memory");
}

struct Counter {
  double ticks_per_insn{1.0};
  double overhead_ticks{0.0};
  [[nodiscard]] double insns(std::uint32_t ticks) const {
    const double t = static_cast<double>(ticks) - overhead_ticks;
    return (t > 0.0) ? (t / ticks_per_insn) : 0.0;
  }
};

Counter calibrate() {
  Counter c{};
  std::uint32_t best_empty = 0xFFFFFFFFU;
  std::uint32_t best_block = 0xFFFFFFFFU;
  for (int i = 0; i < 4; ++i) {
    std::uint32_t t0 = ticks_now();
    const std::uint32_t e = ticks_since(t0);
    best_empty = (e < best_empty) ? e : best_empty;
    t0 = ticks_now();
    nop_block();
    const std::uint32_t b = ticks_since(t0);
    best_block = (b < best_block) ? b : best_block;
  }
  // The block is 10000 NOPs plus its call and return (bl, bx lr).
  c.ticks_per_insn = static_cast<double>(best_block - best_empty) / 10002.0;
  c.overhead_ticks = static_cast<double>(best_empty);
  return c;
}

struct Stat {
  double sum{0.0};
  double max{0.0};
  double min{1e30};
  std::uint32_t n{0U};
  void add(double x) {
    sum += x;
    max = (x > max) ? x : max;
    min = (x < min) ? x : min;
    ++n;
  }
  [[nodiscard]] double mean() const { return (n > 0U) ? (sum / static_cast<double>(n)) : 0.0; }
};

void report(const char* key, double v) {
  sh::write("BENCH ");
  sh::write(key);
  sh::write(" ");
  sh::write_double(v, 6);
  sh::write("\n");
}

void report_stat(const char* key, const Stat& s) {
  sh::write("BENCH ");
  sh::write(key);
  sh::write(" mean ");
  sh::write_double(s.mean(), 6);
  sh::write(" min ");
  sh::write_double(s.min, 6);
  sh::write(" max ");
  sh::write_double(s.max, 6);
  sh::write(" n ");
  sh::write_u32(s.n);
  sh::write("\n");
}

// ---- the reel on the fake HAL, as a board's main() wires it ----
fwtest::FakeClock g_clock;
fwtest::FakeCan g_can;
fwtest::FakeAdc g_adc;
fwtest::FakeEncoder g_enc;
fwtest::FakeMotor g_motor;
fwtest::FakeWatchdog g_wd;
fwtest::FakeStorage g_storage;
fwtest::FakeReset g_reset;
fwtest::FakeEStop g_estop;
hal::BoardFacts g_facts = cdli::board::stm32g474::kFacts;
hal::Hal g_hal{g_clock, g_can, g_adc, g_enc, g_motor, g_wd, g_storage, g_reset, g_estop, g_facts};
ReelController g_reel{g_hal, ReelIdentity{kNode, 0U, 0x7E7EU}};
TensionController g_ctrl{default_control_params(5000.0F)};

std::uint8_t g_bridge_seq = 0U;
std::uint8_t g_cli_seq = 0U;
std::uint8_t g_hb_seq = 0U;
std::uint8_t g_param_seq = 0U;

template <typename T>
void push(const T& m, std::uint8_t node, std::uint16_t epoch) {
  can::Frame f;
  if (!encode(m, node, epoch, f).ok() || !g_can.push_rx(f)) {
    sh::write("bench: cannot queue a frame\n");
    sh::exit(2U);
  }
}

void host_heartbeat(Sender s, std::uint16_t epoch) {
  HostHeartbeat hb{};
  hb.epoch = epoch;
  hb.seq = g_hb_seq++;
  push(hb, static_cast<std::uint8_t>(s), 0U);
}

void setpoint(float tension_N) {
  TensionSetpoints sp{};
  sp.mode = static_cast<std::uint8_t>(SetpointMode::kTrack);
  sp.reel_mask = 0xFFU;
  sp.tension_N.fill(tension_N);
  sp.seq = g_bridge_seq++;
  push(sp, 0U, kBridgeEpoch);
}

void command(Command c, std::int32_t arg = 0) {
  ReelCommand cmd{};
  cmd.sender = static_cast<std::uint8_t>(Sender::kCli);
  cmd.command = static_cast<std::uint8_t>(c);
  cmd.arg = arg;
  cmd.seq = g_cli_seq++;
  push(cmd, kNode, kCliEpoch);
}

void param_get(std::uint16_t id) {
  ParamRequest r{};
  r.sender = static_cast<std::uint8_t>(Sender::kCli);
  r.op = static_cast<std::uint8_t>(ParamOp::kGet);
  r.param_id = id;
  r.seq = g_param_seq++;
  push(r, kNode, kCliEpoch);
}

void tick() {
  g_clock.t_us += g_facts.control_period_us;
  g_enc.value += 3U;  // slow pay-out: the velocity observer has work to do
  g_reel.poll();
  g_can.clear_tx();
}

}  // namespace

int main() {
  systick_start();
  const Counter counter = calibrate();
  report("ticks_per_insn", counter.ticks_per_insn);

  // Boot with a stored parameter block, at rest (~30 N on the cable).
  {
    ParamStore ps(g_storage, kReelParamsVersion);
    const ReelParams p{};
    if (!ps.save(reinterpret_cast<const std::uint8_t*>(&p), sizeof(p))) {
      sh::write("bench: parameter save failed\n");
      return 2;
    }
  }
  g_clock.t_us = 1000000U;
  g_adc.counts = 41U;
  g_reel.init();
  host_heartbeat(Sender::kBridge, kBridgeEpoch);
  host_heartbeat(Sender::kCli, kCliEpoch);
  tick();
  param_get(1U);  // the parameter path, for the stack's high-water mark
  tick();
  command(Command::kSelfTest);
  tick();
  command(Command::kArm);
  tick();
  command(Command::kSetLengthOffset, 2500000);
  tick();
  setpoint(30.0F);
  tick();
  if (g_reel.state() != State::kActive) {
    sh::write("bench: the reel did not reach ACTIVE (state ");
    sh::write_u32(static_cast<std::uint32_t>(g_reel.state()));
    sh::write(")\n");
    return 3;
  }

  // Fast ticks in ACTIVE with 1 kHz setpoints. A pass is classified by what ran in it: the
  // control task alone, the control task with a setpoint frame to decode, or the control task
  // plus the 1 kHz status (and the slower telemetry/heartbeat/housekeeping) tasks.
  Stat tick_quiet;
  Stat tick_setpoint;
  Stat pass_status;
  Stat pass_telemetry;
  Stat pass_any;
  const Scheduler& sched = g_reel.scheduler();
  for (std::uint32_t i = 0U; i < 2000U; ++i) {
    const bool frame = (i % 5U) == 2U;
    if (frame) {
      setpoint(30.0F + static_cast<float>(i % 7U));
    }
    const std::uint32_t status_before = sched.stats(TaskId::kStatus).runs;
    const std::uint32_t telemetry_before = sched.stats(TaskId::kTelemetry).runs;
    g_clock.t_us += g_facts.control_period_us;
    g_enc.value += 3U;
    const std::uint32_t t0 = ticks_now();
    g_reel.poll();
    const double n = counter.insns(ticks_since(t0));
    g_can.clear_tx();
    pass_any.add(n);
    const bool status = sched.stats(TaskId::kStatus).runs != status_before;
    const bool telemetry = sched.stats(TaskId::kTelemetry).runs != telemetry_before;
    if (telemetry) {
      pass_telemetry.add(n);
    } else if (status) {
      pass_status.add(n);
    } else if (frame) {
      tick_setpoint.add(n);
    } else {
      tick_quiet.add(n);
    }
  }
  if (g_reel.state() != State::kActive) {
    sh::write("bench: the reel left ACTIVE during the run\n");
    return 4;
  }

  // The tension-control step alone (PID + feed-forward + anti-windup), on varying inputs.
  Stat step;
  volatile float sink = 0.0F;
  for (std::uint32_t i = 0U; i < 1000U; ++i) {
    const float sp = 200.0F + static_cast<float>(i % 50U);
    const float meas = 195.0F + static_cast<float>(i % 13U);
    const float v = 0.01F * static_cast<float>(static_cast<int>(i % 21U) - 10);
    const std::uint32_t t0 = ticks_now();
    const float out = g_ctrl.update(sp, meas, v, 0.5F, 200.0e-6F);
    step.add(counter.insns(ticks_since(t0)));
    sink = out;
  }
  (void)sink;

  // The codec alone: one setpoint frame decoded, one status frame encoded.
  Stat decode_sp;
  Stat encode_st;
  for (std::uint32_t i = 0U; i < 100U; ++i) {
    TensionSetpoints sp{};
    sp.mode = static_cast<std::uint8_t>(SetpointMode::kTrack);
    sp.reel_mask = 0xFFU;
    sp.tension_N.fill(100.0F + static_cast<float>(i));
    sp.seq = static_cast<std::uint8_t>(i);
    can::Frame f;
    if (!encode(sp, 0U, kBridgeEpoch, f).ok()) {
      return 5;
    }
    TensionSetpoints back{};
    std::uint8_t node = 0U;
    std::uint32_t t0 = ticks_now();
    const bool ok = decode(f, kBridgeEpoch, back, node).ok();
    decode_sp.add(counter.insns(ticks_since(t0)));
    ReelStatus st{};
    st.tension_N = 100.0F;
    st.length_m = 2.5;
    st.seq = static_cast<std::uint8_t>(i);
    t0 = ticks_now();
    const bool ok2 = encode(st, kNode, 0x7E7EU, f).ok();
    encode_st.add(counter.insns(ticks_since(t0)));
    if (!ok || !ok2) {
      return 6;
    }
  }

  report_stat("control_step_insns", step);
  report_stat("tick_insns", tick_quiet);
  report_stat("tick_with_setpoint_insns", tick_setpoint);
  report_stat("pass_with_status_insns", pass_status);
  report_stat("pass_with_telemetry_insns", pass_telemetry);
  report_stat("pass_any_insns", pass_any);
  report_stat("decode_setpoints_insns", decode_sp);
  report_stat("encode_status_insns", encode_st);
  report("stack_high_water_bytes", static_cast<double>(cdli::board::cortex_m4::stack_high_water()));
  report("stack_size_bytes", static_cast<double>(cdli::board::cortex_m4::stack_size()));
  return 0;
}
