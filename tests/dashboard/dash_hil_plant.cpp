// SPDX-License-Identifier: Apache-2.0
// A one-reel stand-in for the simulator behind a cdli-reel's HIL slot, for the dashboard's
// browser test: the same reel plant the board's built-in mode runs, stepped at 1 kHz, with a
// cable cut injected on SIGUSR1 (the fault the test shows on the page). Until cdli-sim takes
// fault injections at run time this is the only way to cut a live reel's cable.
//   dash-hil-plant --instance NAME --slot K
#include <fcntl.h>
#include <sched.h>
#include <sys/mman.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <new>
#include <string>

#include "cdli/plant/reel_plant.hpp"
#include "reel/hil_slot.hpp"

namespace {
volatile std::sig_atomic_t g_stop = 0;
volatile std::sig_atomic_t g_cut = 0;
void on_stop(int) {
  g_stop = 1;
}
void on_cut(int) {
  g_cut = 1;
}
std::uint64_t mono_ns() {
  timespec ts{};
  (void)clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1000000000ULL + static_cast<std::uint64_t>(ts.tv_nsec);
}
}  // namespace

int main(int argc, char** argv) {
  std::string instance;
  unsigned slot = 0;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--instance") {
      instance = argv[i + 1];
    } else if (a == "--slot") {
      slot = static_cast<unsigned>(std::strtoul(argv[i + 1], nullptr, 10));
    }
  }
  if (instance.empty() || slot >= cdli::board::kHilSlots) {
    std::fprintf(stderr, "usage: dash-hil-plant --instance NAME --slot 0..15\n");
    return 2;
  }
  const std::string name = "/cdli-hil-" + instance;
  const int fd = shm_open(name.c_str(), O_CREAT | O_RDWR, 0600);
  if (fd < 0 || ftruncate(fd, static_cast<off_t>(sizeof(cdli::board::HilRegion))) != 0) {
    std::fprintf(stderr, "dash-hil-plant: cannot create %s: %s\n", name.c_str(), std::strerror(errno));
    return 1;
  }
  void* mem = mmap(nullptr, sizeof(cdli::board::HilRegion), PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
  (void)close(fd);
  if (mem == MAP_FAILED) return 1;
  auto* region = new (mem) cdli::board::HilRegion{};
  cdli::board::HilSlot& s = region->slot[slot];

  cdli::plant::ReelPlantParams pp{};
  pp.encoder_counter_bits = 32U;
  cdli::plant::ReelPlant plant(pp);
  plant.reset(2.5, 40.0);  // as the board's built-in plant: a taut cable at rest on the brake
  plant.set_brake(true);
  cdli::board::HilSensors sens{};
  auto publish = [&](std::uint64_t now) {
    sens.encoder_count = plant.encoder_count();
    sens.adc_counts = plant.adc_counts();
    sens.driver_fault = 0U;
    sens.estop = 0U;
    sens.measured_current_A = static_cast<float>(plant.measured_current_A());
    sens.temperature_C = static_cast<float>(plant.temperature_C());
    sens.bus_voltage_V = static_cast<float>(plant.bus_voltage_V());
    sens.encoder_ok = 1U;
    sens.sim_time_ns = now;
    cdli::board::seqlock_write(s.sensors_seq, s.sensors, sens);
  };
  publish(mono_ns());
  region->slots = cdli::board::kHilSlots;
  region->version = cdli::board::kHilVersion;
  std::atomic_thread_fence(std::memory_order_release);
  region->magic = cdli::board::kHilMagic;
  (void)std::signal(SIGTERM, on_stop);
  (void)std::signal(SIGINT, on_stop);
  (void)std::signal(SIGUSR1, on_cut);
  // The reels run SCHED_FIFO 50 when permitted: a plant left at SCHED_OTHER would be starved
  // and its ADC would look stuck to the reel. Without the permission it runs as it can.
  sched_param sp{};
  sp.sched_priority = 50;
  (void)sched_setscheduler(0, SCHED_FIFO, &sp);
  std::printf("dash-hil-plant: %s slot %u ready\n", name.c_str(), slot);
  std::fflush(stdout);

  timespec next{};
  (void)clock_gettime(CLOCK_MONOTONIC, &next);
  std::uint64_t last = mono_ns();
  bool cut = false;
  const pid_t parent = getppid();
  // A test runner killed on its timeout leaves no helper behind: exit with the parent.
  while (g_stop == 0 && getppid() == parent) {
    next.tv_nsec += 1000000;
    if (next.tv_nsec >= 1000000000) {
      next.tv_nsec -= 1000000000;
      ++next.tv_sec;
    }
    (void)clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
    if (g_cut != 0 && !cut) {
      plant.cut_cable();
      cut = true;
      std::printf("dash-hil-plant: cable cut\n");
      std::fflush(stdout);
    }
    cdli::board::HilActuators act{};
    // Until the reel has written its actuators once, the brake stays on (as at power-on).
    if (s.actuators_seq.load(std::memory_order_acquire) != 0U &&
        cdli::board::seqlock_read(s.actuators_seq, s.actuators, act)) {
      plant.set_current_command_A(act.enable != 0U ? static_cast<double>(act.current_cmd_A) : 0.0);
      plant.set_brake(act.brake != 0U);
    }
    const std::uint64_t now = mono_ns();
    const double dt_s = static_cast<double>(now - last) * 1e-9;
    last = now;
    if (dt_s > 0.0) (void)plant.step(dt_s > 0.01 ? 0.01 : dt_s);
    publish(now);
  }
  (void)munmap(mem, sizeof(cdli::board::HilRegion));
  (void)shm_unlink(name.c_str());
  return 0;
}
