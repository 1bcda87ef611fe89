// SPDX-License-Identifier: Apache-2.0
#include "cdli/bridge/recorder.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>

namespace cdli::bridge {

CycleRecorder::CycleRecorder(std::size_t rows, std::size_t after_stop)
    : rows_(rows == 0U ? 1U : rows), data_(rows_ * kCols, 0.0F), stamps_s_(rows_, 0.0), after_left_(after_stop) {}

void CycleRecorder::record(double t_s, double dt_s, const control::MachineController& ctl,
                           const control::MachineOutputs& out,
                           const std::array<const control::ReelLink*, 4>& links) noexcept {
  if (stopping_) {
    if (after_left_ == 0U) return;
    --after_left_;
  }
  float* r = &data_[next_ * kCols];
  std::size_t c = 0;
  const auto put = [&](double v) { r[c++] = static_cast<float>(v); };
  stamps_s_[next_] = t_s;
  put(0.0);  // the stamp is kept in double (stamps_s_): CLOCK_MONOTONIC seconds need more than a float
  put(dt_s * 1e3);
  put(static_cast<double>(out.state));
  for (std::size_t p = 0; p < 2; ++p) {
    const control::PlatformReport& rep = out.platform[p];
    const control::PlatformOutputs& po = ctl.platform(static_cast<int>(p)).output();
    const control::PlatformInputs& in = ctl.inputs(static_cast<int>(p));
    put(static_cast<double>(rep.hazards));
    put(static_cast<double>(po.flags));
    put(static_cast<double>(rep.stop));
    const mech::Mat3& Q = po.pose.Q;
    put(po.pose.p.x());
    put(po.pose.p.y());
    put(po.pose.p.z());
    // Q = Rz(yaw) Ry(pitch) Rx(roll), as mech::rpy_to_matrix.
    put(std::atan2(Q(2, 1), Q(2, 2)));
    put(std::asin(-std::fmax(-1.0, std::fmin(1.0, Q(2, 0)))));
    put(std::atan2(Q(1, 0), Q(0, 0)));
    for (int k = 0; k < 6; ++k) put(po.twist_G(k));
    for (int k = 0; k < 6; ++k) put(po.accel_G(k));
    put(in.imu_valid ? (in.now_s - in.imu.t_s) * 1e3 : -1.0);
    for (int k = 0; k < 3; ++k) put(in.imu.gyro_imu_rad_s(k));
    put(po.h_a_G(2));
    for (int k = 0; k < 6; ++k) put(po.h_o_cm_G(k));
    put(po.load_N);
    put(po.otd_margin_N);
    put(static_cast<double>(rep.mode));
    for (std::uint8_t i = 0; i < 8U; ++i) {
      const control::ReelInput& ri = in.reels[i];
      const control::ReelLink* link = links[p * 2U + i / 4U];
      put(rep.setpoints_N(i));
      put(ri.tension_N);
      put(ri.length_m);
      put(ri.velocity_m_s);
      put(link != nullptr ? static_cast<double>(link->reel(i).status_age) : -1.0);
      put(ri.valid ? 1.0 : 0.0);
    }
  }
  next_ = (next_ + 1U) % rows_;
  if (count_ < rows_) ++count_;
}

const float* CycleRecorder::row(std::size_t i) const {
  return &data_[((next_ + rows_ - count_ + i) % rows_) * kCols];
}

std::vector<std::string> CycleRecorder::column_names() {
  std::vector<std::string> n{"t_s", "dt_ms", "host"};
  static const char* const kPlat[] = {
      "hz", "fl",   "stop",  "x",     "y",     "z",     "roll",  "pitch", "yaw",  "vx",         "vy",  "vz",
      "wx", "wy",   "wz",    "ax",    "ay",    "az",    "alx",   "aly",   "alz",  "imu_age_ms", "gx",  "gy",
      "gz", "fz_a", "ho_fx", "ho_fy", "ho_fz", "ho_mx", "ho_my", "ho_mz", "load", "margin",     "mode"};
  static const char* const kReel[] = {"sp", "T", "len", "v", "age", "ok"};
  for (int p = 0; p < 2; ++p) {
    for (const char* s : kPlat) n.push_back(std::string(s) + std::to_string(p));
    for (int i = 0; i < 8; ++i) {
      for (const char* s : kReel) n.push_back(std::string(s) + std::to_string(p * 8 + i));
    }
  }
  return n;
}

std::string CycleRecorder::write_csv(const std::string& path) const {
  FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return "cannot write the bridge recorder to " + path + ": " + std::strerror(errno);
  const std::vector<std::string> names = column_names();
  bool ok = names.size() == kCols;
  for (std::size_t c = 0; c < names.size(); ++c)
    ok = std::fprintf(f, "%s%s", c != 0U ? "," : "", names[c].c_str()) > 0 && ok;
  ok = std::fputc('\n', f) != EOF && ok;
  for (std::size_t i = 0; i < count_ && ok; ++i) {
    const float* r = row(i);
    ok = std::fprintf(f, "%.6f", stamps_s_[(next_ + rows_ - count_ + i) % rows_]) > 0 && ok;
    for (std::size_t c = 1; c < kCols; ++c) ok = std::fprintf(f, ",%.6g", static_cast<double>(r[c])) > 0 && ok;
    ok = std::fputc('\n', f) != EOF && ok;
  }
  ok = std::fclose(f) == 0 && ok;
  return ok ? std::string{} : "cannot write the bridge recorder to " + path;
}

}  // namespace cdli::bridge
