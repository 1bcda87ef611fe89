// SPDX-License-Identifier: Apache-2.0
#include "reel/linux_board.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace cdli::board {

namespace {

std::uint64_t mono_ns() {
  timespec ts{};
  (void)clock_gettime(CLOCK_MONOTONIC, &ts);
  return (static_cast<std::uint64_t>(ts.tv_sec) * 1000000000ULL) + static_cast<std::uint64_t>(ts.tv_nsec);
}

std::string errno_text(int e) {
  return std::string(std::strerror(e));
}

fw::hal::ResetCause parse_cause(const char* s) {
  if (std::strncmp(s, "watchdog", 8) == 0) return fw::hal::ResetCause::kWatchdog;
  if (std::strncmp(s, "software", 8) == 0) return fw::hal::ResetCause::kSoftware;
  return fw::hal::ResetCause::kPowerOn;
}

// Written from the watchdog thread just before the "reset": open/write/close only.
void write_cause(const std::string& path, const char* cause) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    return;
  }
  const ssize_t n = ::write(fd, cause, std::strlen(cause));
  (void)n;
  (void)::close(fd);
}

}  // namespace

std::uint32_t LinuxBoard::Clock::now_us() {
  return static_cast<std::uint32_t>(mono_ns() / 1000ULL);
}

bool LinuxBoard::Clock::sample_time_us(std::uint32_t& t_us) {
  if (hil_io == nullptr) return false;
  t_us = static_cast<std::uint32_t>(hil_io->sensors.sim_time_ns / 1000ULL);
  return true;
}

void LinuxBoard::Watchdog::kick() {
  last_kick_ns.store(mono_ns(), std::memory_order_release);
}

bool LinuxBoard::FileStorage::read(std::size_t off, std::uint8_t* d, std::size_t n) {
  if ((fd < 0) || ((off + n) > size())) return false;
  std::memset(d, 0xFF, n);  // erased flash reads as 0xFF; a short file is erased space
  const ssize_t r = ::pread(fd, d, n, static_cast<off_t>(off));
  return r >= 0;
}

bool LinuxBoard::FileStorage::write(std::size_t off, const std::uint8_t* d, std::size_t n) {
  if ((fd < 0) || ((off + n) > size())) return false;
  const ssize_t w = ::pwrite(fd, d, n, static_cast<off_t>(off));
  return (w == static_cast<ssize_t>(n)) && (::fdatasync(fd) == 0);
}

LinuxBoard::LinuxBoard() = default;

LinuxBoard::~LinuxBoard() {
  stop_.store(true);
  if (wd_thread_.joinable()) {
    wd_thread_.join();
  }
  if (hil_ != nullptr) {
    (void)::munmap(hil_, hil_bytes_);
  }
  if (storage_.fd >= 0) {
    (void)::close(storage_.fd);
  }
}

std::string LinuxBoard::open(const LinuxBoardOptions& opt) {
  if ((opt.control_period_us < linux_board::kMinControlPeriodUs) ||
      (opt.control_period_us > linux_board::kMaxControlPeriodUs)) {
    return "the control period " + std::to_string(opt.control_period_us) + " us is outside " +
           std::to_string(linux_board::kMinControlPeriodUs) + ".." + std::to_string(linux_board::kMaxControlPeriodUs) +
           " us";
  }
  facts_ = linux_board::kFacts;
  facts_.control_period_us = opt.control_period_us;
  const std::uint32_t trip_us = linux_board::kFacts.period_trip_count * linux_board::kFacts.control_period_us;
  const std::uint32_t trips = (trip_us + opt.control_period_us - 1U) / opt.control_period_us;
  facts_.period_trip_count = static_cast<std::uint16_t>(trips < 0xFFFFU ? trips : 0xFFFFU);
  auto port = can::open_port(opt.bus);
  if (!port.port) {
    return port.error;
  }
  can_ = std::move(port.port);

  storage_.fd = ::open(opt.storage_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (storage_.fd < 0) {
    return "cannot open the parameter file '" + opt.storage_path + "': " + errno_text(errno) +
           " (pass a writable path with --params)";
  }
  reset_path_ = opt.storage_path + ".reset";
  {
    char buf[16] = {};
    const int fd = ::open(reset_path_.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd >= 0) {
      const ssize_t n = ::read(fd, buf, sizeof(buf) - 1U);
      (void)n;
      (void)::close(fd);
    }
    reset_.why = parse_cause(buf);
    write_cause(reset_path_, "power-on");  // the next start is a power-on unless told otherwise
  }

  if (opt.hil.empty()) {
    plant::ReelPlantParams pp{};
    pp.encoder_counter_bits = 32U;  // what Enc::counter_bits() tells the core
    plant_ = std::make_unique<plant::ReelPlant>(pp);
    // A taut cable at rest, held by the brake, as a reel is found at power-on.
    plant_->reset(opt.plant_far_end_m, 40.0);
    io_.actuators.brake = 1U;
    io_.sensors.encoder_ok = 1U;
  } else {
    const std::string name = "/cdli-hil-" + opt.hil;
    const int fd = ::shm_open(name.c_str(), O_RDWR, 0);
    if (fd < 0) {
      return "cannot open the HIL region " + name + ": " + errno_text(errno) +
             " (start the simulator first, or omit --hil to use the built-in plant)";
    }
    hil_bytes_ = sizeof(HilRegion);
    void* p = ::mmap(nullptr, hil_bytes_, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
    (void)::close(fd);
    if (p == MAP_FAILED) {
      return "cannot map the HIL region " + name + ": " + errno_text(errno);
    }
    hil_ = static_cast<HilRegion*>(p);
    if ((hil_->magic != kHilMagic) || (hil_->version != kHilVersion) || (opt.hil_index >= hil_->slots)) {
      return "the HIL region " + name + " has another layout or fewer slots (simulator and cdli-reel differ)";
    }
    hil_index_ = opt.hil_index;
    clock_.hil_io = &io_;
    tick_seen_ = hil_->tick_seq.load(std::memory_order_acquire);
  }
  estop_.io_ = &io_;
  before_poll(0.0);

  hal_ = std::make_unique<fw::hal::Hal>(
      fw::hal::Hal{clock_, *can_, adc_, enc_, motor_, wd_, storage_, reset_, estop_, facts_});
  watchdog_ms_ = opt.watchdog_ms;
  wd_.kick();
  wd_thread_ = std::thread([this] { watchdog_loop(); });
  return {};
}

void LinuxBoard::watchdog_loop() {
  while (!stop_.load()) {
    timespec ts{0, 10L * 1000L * 1000L};
    (void)nanosleep(&ts, nullptr);
    // The kick first, then the clock: the other way round a kick landing between the two reads
    // made the age wrap to ~2^64 ns and "reset" a healthy reel (seen under ASan in CI).
    const std::uint64_t kicked_ns = wd_.last_kick_ns.load(std::memory_order_acquire);
    const std::uint64_t now_ns = mono_ns();
    const std::uint64_t age_ns = (now_ns > kicked_ns) ? (now_ns - kicked_ns) : 0U;
    if (age_ns > static_cast<std::uint64_t>(watchdog_ms_) * 1000000ULL) {
      // What the IWDG does: a reset. The process restarts itself and reports the cause.
      write_cause(reset_path_, "watchdog");
      static const char kMsg[] = "cdli-reel: hardware watchdog expired, resetting\n";
      const ssize_t n = ::write(2, kMsg, sizeof(kMsg) - 1U);
      (void)n;
      ::_exit(75);
    }
  }
}

void LinuxBoard::before_poll(double dt_s) {
  if (plant_) {
    plant_->set_current_command_A((io_.actuators.enable != 0U) ? io_.actuators.current_cmd_A : 0.0);
    plant_->set_brake(io_.actuators.brake != 0U);
    if (dt_s > 0.0) {
      (void)plant_->step(dt_s);
    }
    io_.sensors.adc_counts = plant_->adc_counts();
    io_.sensors.encoder_count = plant_->encoder_count();
    io_.sensors.measured_current_A = static_cast<float>(plant_->measured_current_A());
    io_.sensors.temperature_C = static_cast<float>(plant_->temperature_C());
    io_.sensors.bus_voltage_V = static_cast<float>(plant_->bus_voltage_V());
    return;
  }
  if (hil_ != nullptr) {
    HilSlot& s = hil_->slot[hil_index_];
    if (!seqlock_read(s.sensors_seq, s.sensors, io_.sensors)) {
      ++hil_misses_;  // the simulator was writing: keep the last good sample
    }
  }
}

bool LinuxBoard::wait_for_tick(const timespec& deadline) {
  if (hil_ == nullptr) return false;
  const bool ticked = hil_futex_wait(hil_->tick_seq, tick_seen_, deadline);
  tick_seen_ = hil_->tick_seq.load(std::memory_order_acquire);
  return ticked;
}

void LinuxBoard::answer_tick() {
  if (hil_ == nullptr) return;
  const std::uint32_t n = hil_->acks.fetch_add(1U, std::memory_order_acq_rel) + 1U;
  if (n >= hil_->expected.load(std::memory_order_relaxed)) hil_futex_wake(hil_->acks, 1);
}

void LinuxBoard::after_poll() {
  ++tick_;
  io_.actuators.tick = tick_;
  if (hil_ != nullptr) {
    HilSlot& s = hil_->slot[hil_index_];
    seqlock_write(s.actuators_seq, s.actuators, io_.actuators);
  }
}

}  // namespace cdli::board
