// SPDX-License-Identifier: Apache-2.0
// Cost of the per-cycle protocol work: one bus cycle is 1 setpoint encode, 4 status decodes
// (shipped 2x4 layout) and their E2E checks, per bus.
#include <benchmark/benchmark.h>

#include "can/can_backends.hpp"
#include "cdli/protocol/e2e.hpp"
#include "cdli/protocol/protocol.hpp"

using namespace cdli;
using namespace cdli::protocol;

static void BM_EncodeTensionSetpoints(benchmark::State& st) {
  TensionSetpoints m{};
  m.mode = 1;
  m.reel_mask = 0xFF;
  m.tension_N.fill(512.25F);
  can::Frame f;
  for (auto _ : st) {
    ++m.seq;
    benchmark::DoNotOptimize(encode(m, 0U, 0x1234U, f));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_EncodeTensionSetpoints);

static void BM_DecodeReelStatus(benchmark::State& st) {
  ReelStatus s{};
  s.tension_N = 800.0F;
  s.length_m = 2.5;
  can::Frame f;
  if (!encode(s, 3U, 0x1234U, f).ok()) {
    st.SkipWithError("encode failed");
    return;
  }
  ReelStatus o{};
  std::uint8_t node = 0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(decode(f, 0x1234U, o, node));
    benchmark::DoNotOptimize(o);
  }
}
BENCHMARK(BM_DecodeReelStatus);

static void BM_SeqCheck(benchmark::State& st) {
  SeqChecker c;
  std::uint8_t s = 0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(c.check(s++));
  }
}
BENCHMARK(BM_SeqCheck);

static void BM_MemBusSendReceive(benchmark::State& st) {
  auto a = can::open_port("mem:bench");
  auto b = can::open_port("mem:bench");
  if (!a.port || !b.port) {
    st.SkipWithError("mem bus open failed");
    return;
  }
  can::Frame f;
  f.id = 0x100;
  f.len = 16;
  f.flags = can::kFlagFd | can::kFlagBrs;
  can::Frame r;
  for (auto _ : st) {
    benchmark::DoNotOptimize(a.port->send(f));
    benchmark::DoNotOptimize(b.port->receive(r));
  }
}
BENCHMARK(BM_MemBusSendReceive);

BENCHMARK_MAIN();
