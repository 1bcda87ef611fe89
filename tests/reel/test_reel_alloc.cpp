// SPDX-License-Identifier: Apache-2.0
// Zero allocations after init: the reel controller on the Linux board with the built-in plant,
// driven through a whole arm / home / track cycle over the in-memory bus, with every
// operator new and malloc of this program counted (alloc_guard replaces them).
#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <string>

#include "can/can_backends.hpp"
#include "core/reel_controller.hpp"
#include "host_peer.hpp"
#include "reel/alloc_guard.hpp"
#include "reel/linux_board.hpp"

using namespace cdli;
namespace ag = cdli::board::alloc_guard;

TEST(ReelAllocation, ZeroAllocationsAfterInitThroughAFullArmHomeTrackCycle) {
  const std::string nvm = "/tmp/cdli-test-alloc-" + std::to_string(getpid()) + ".nvm";
  (void)unlink(nvm.c_str());
  board::LinuxBoard b;
  board::LinuxBoardOptions opt;
  opt.bus = "mem:alloc-test";
  opt.storage_path = nvm;
  opt.plant_far_end_m = 1.5;
  // The emulated IWDG is not under test here; under ASan on a loaded machine a 100 ms stall of
  // this test thread is possible and would "reset" (exit) the test process.
  opt.watchdog_ms = 10000U;
  ASSERT_EQ(b.open(opt), "");
  auto host_port = can::open_port("mem:alloc-test");
  ASSERT_TRUE(host_port.port);
  test::HostPeer host(*host_port.port, 1U);
  fw::ReelController reel(b.hal(), fw::ReelIdentity{1U, 0U, 0x5151U});
  reel.init();

  // The board's period monitor trips on ten late periods in a row (the MCU's rule): paced by
  // usleep under SCHED_OTHER beside another test on 2 cores, this loop met it now and then (a
  // loop-timing fault, not an allocation). It runs as the cdli-reel process does: SCHED_FIFO
  // when permitted, reported when not.
  sched_param sp{};
  sp.sched_priority = 50;
  const int fifo_rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
  if (fifo_rc != 0) std::fprintf(stderr, "note: SCHED_FIFO not permitted (%d): periods may run late\n", fifo_rc);

  // GIVEN init is done WHEN the reel is configured, armed, homed and tracks for 3 s
  ag::arm(ag::Mode::kCount);
  std::uint32_t t_us = 0U;
  const double dt = 1e-3;
  int active_ticks = 0;
  for (int k = 0; k < 3500; ++k) {
    if (k % 100 == 0) host.heartbeats();
    if (k == 5) (void)host.param(protocol::ParamOp::kSave, 0U, 0.0F);
    if (k == 30) (void)host.command(protocol::Command::kClearFaults);
    if (k == 40) (void)host.command(protocol::Command::kArm);
    if (k == 300) (void)host.command(protocol::Command::kSetLengthOffset, 1500000);
    // Once armed the reel expects a setpoint every cycle: hold-minimum until homed, then track.
    if (k > 35 && k <= 310) (void)host.setpoint(30.0F, protocol::SetpointMode::kHoldMinimum);
    if (k > 310) (void)host.setpoint(200.0F + 100.0F * static_cast<float>((k / 500) % 2));
    b.before_poll(dt);
    reel.poll();
    b.after_poll();
    host.poll();
    if (reel.state() == protocol::ReelState::kActive) ++active_ticks;
    // The board's clock is real time: pace the loop so the scheduler sees 1 ms periods.
    t_us += 1000U;
    usleep(1000);
  }
  const std::uint64_t n = ag::allocations_after_arm();
  ag::disarm();
  sp.sched_priority = 0;
  if (fifo_rc == 0) {
    EXPECT_EQ(pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp), 0);
  }
  // THEN nothing allocated, and the cycle really ran (not a vacuous pass)
  EXPECT_EQ(n, 0U);
  EXPECT_GT(active_ticks, 2000) << "state " << static_cast<int>(reel.state()) << " faults 0x" << std::hex
                                << reel.faults() << " first 0x" << reel.safety().first_fault() << " reason " << std::dec
                                << static_cast<int>(reel.safety().first_reason());
  EXPECT_GT(host.statuses_seen, 3000U);
  (void)unlink(nvm.c_str());
  (void)unlink((nvm + ".reset").c_str());
}

TEST(ReelAllocationDeathTest, AnAllocationAfterArmingAbortsInAbortMode) {
  EXPECT_DEATH(
      {
        ag::arm(ag::Mode::kAbort);
        volatile int* p = new int(3);
        (void)p;
      },
      "heap allocation after init");
}

TEST(ReelAllocationDeathTest, MallocAfterArmingAbortsToo) {
  EXPECT_DEATH(
      {
        ag::arm(ag::Mode::kAbort);
        void* volatile p = std::malloc(16);
        (void)p;
      },
      "heap allocation after init");
}
