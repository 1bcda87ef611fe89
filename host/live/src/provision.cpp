// SPDX-License-Identifier: Apache-2.0
#include "cdli/live/provision.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "core/param_store.hpp"
#include "core/reel_params.hpp"
#include "reel/board_facts.hpp"

namespace cdli::live {

namespace {

// The Linux board's flash file, the same layout as LinuxBoard::FileStorage: 4 KiB, erased bytes
// read as 0xFF.
class FlashFile final : public fw::hal::Storage {
 public:
  explicit FlashFile(int fd) : fd_(fd) {}
  [[nodiscard]] std::size_t size() const override { return 4096U; }
  bool read(std::size_t off, std::uint8_t* d, std::size_t n) override {
    if ((off + n) > size()) return false;
    std::memset(d, 0xFF, n);
    return ::pread(fd_, d, n, static_cast<off_t>(off)) >= 0;
  }
  bool write(std::size_t off, const std::uint8_t* d, std::size_t n) override {
    if ((off + n) > size()) return false;
    return ::pwrite(fd_, d, n, static_cast<off_t>(off)) == static_cast<ssize_t>(n);
  }

 private:
  int fd_;
};

}  // namespace

std::string provision_reel_params(const std::string& path, const mech::Machine& machine,
                                  std::uint32_t control_period_us) {
  const std::uint32_t period_us =
      control_period_us != 0U ? control_period_us : board::linux_board::kFacts.control_period_us;
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return "cannot create the reel parameter file " + path + ": " + std::strerror(errno);
  FlashFile flash(fd);
  fw::ParamStore ps(flash, fw::kReelParamsVersion);
  fw::ReelParams p{};
  p.control = fw::default_control_params(1.0e6F / static_cast<float>(period_us));
  p.safety.tension_min_N = static_cast<float>(machine.tension_min_N);
  p.safety.tension_max_N = static_cast<float>(machine.tension_max_N);
  p.pretension_N = static_cast<float>(machine.tension_min_N);
  const bool ok = ps.save(reinterpret_cast<const std::uint8_t*>(&p), sizeof(p));
  const bool synced = ::fsync(fd) == 0;
  (void)::close(fd);
  if (!ok || !synced) return "cannot write the reel parameters to " + path;
  return {};
}

}  // namespace cdli::live
