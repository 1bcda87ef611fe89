// SPDX-License-Identifier: Apache-2.0
#pragma once
// The walker's gait: both feet's action wrench h_a_PF (foot on platform, G_PF axes, about the
// F/T origin) and stance timing, as one periodic loop of `period_s()`. Built once (it allocates);
// every query afterwards is allocation-free, for the 1 kHz path.
//
// Sources: an OpenSim .mot file (cdli::haptics::gait loader, columns auto-detected or mapped),
// or the parametric gait of parametric_gait(). Both pass through from_gaits(), which cuts one
// stride per foot out of the converted data and loops it:
//  - period T = the mean heel-strike-to-heel-strike interval over both feet's complete strides;
//  - per foot a window of length T around its first complete stance, its two ends in the middle
//    of that foot's swings (where the force is exactly zero, so the seam carries no step); the
//    windows keep the file's relative phase of the two feet (loop time u = 0 is the file time of
//    foot 0's window start);
//  - stance k runs from one sample before the first sample above the stance threshold to one
//    sample after the last, so that the (linearly interpolated) wrench is zero at both ends.
// Feet: index 0 is the left foot (platform 0), 1 the right foot (platform 1).
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "cdli/haptics/gait.hpp"

namespace cdli::sim {

// Where one foot is in the loop at loop time u.
struct GaitPhase {
  bool stance{false};
  double since_s{0.0};     // time since this phase began
  double duration_s{0.0};  // the phase's whole duration
};

struct GaitFileOptions {
  std::string path;
  // Optional column map (docs/gait.md): "left.force = a b c" lines. Empty: auto-detect.
  std::string column_map_path;
  // Explicit columns, used when set (they win over the map file and the detection).
  std::optional<std::array<haptics::gait::FootColumns, 2>> columns;
  haptics::gait::GaitConfig convert{};
};

struct ParametricGaitParams {
  double speed_m_s{1.0};
  double cadence_steps_min{105.0};
  double body_mass_kg{67.0};
  double step_width_m{0.2};    // lateral distance of the two feet's lines (the walker uses it)
  double double_support{0.2};  // fraction of the cycle with both feet on the ground
  double vertical_shape{0.4};  // B/A of F_z = A sin(pi s) + B sin(3 pi s); 0.4: peaks 1.15 BW
  double shear_bw{0.2};        // fore-aft: braking then propulsion, +-shear_bw * BW
  double lateral_bw{0.05};     // medial push of the ground on the foot
  double free_moment_Nm{3.0};  // +- about z
  double heel_x_m{-0.09};      // CoP at heel strike, relative to the mid-foot F/T origin
  double toe_x_m{0.10};        // CoP at toe-off
  double rate_hz{1000.0};
};

// The parametric gait as the loader's structure, [0] left, [1] right, over `strides` strides
// (the right foot strikes at t = 0.5 T, the left at t = 0). Errors (non-positive or non-finite
// parameters, double support outside [0, 0.5)) return nullopt and set `error`.
std::optional<std::array<haptics::gait::Gait, 2>> parametric_gait(const ParametricGaitParams& p, int strides,
                                                                  std::string& error);

class GaitSource {
 public:
  // Loops converted gaits ([0] left, [1] right). `speed_m_s` <= 0: the mean belt speed of the
  // gaits' stances (the treadmill's), else this walking speed.
  static std::optional<GaitSource> from_gaits(const std::array<haptics::gait::Gait, 2>& feet, double body_mass_kg,
                                              double speed_m_s, std::string& error);
  static std::optional<GaitSource> from_file(const GaitFileOptions& opt, std::string& error);
  static std::optional<GaitSource> parametric(const ParametricGaitParams& p, std::string& error);

  [[nodiscard]] double period_s() const { return period_s_; }
  [[nodiscard]] double speed_m_s() const { return speed_m_s_; }
  [[nodiscard]] double cadence_steps_min() const { return 120.0 / period_s_; }
  [[nodiscard]] double stride_length_m() const { return speed_m_s_ * period_s_; }
  [[nodiscard]] double step_length_m() const { return 0.5 * stride_length_m(); }
  [[nodiscard]] double body_mass_kg() const { return body_mass_kg_; }
  [[nodiscard]] double stance_s(int foot) const { return foot_[idx(foot)].stance_s; }
  [[nodiscard]] double stance_on_s(int foot) const { return foot_[idx(foot)].on_s; }
  // A loop time at which both feet stand: the heel strike of foot 1 (the start of a double support).
  [[nodiscard]] double double_support_start_s() const;

  // Queries at loop time u (any real u: it is wrapped into [0, T)). Allocation-free.
  [[nodiscard]] GaitPhase phase(int foot, double u) const;
  [[nodiscard]] haptics::Wrench h_a_PF(int foot, double u) const;  // linear between samples
  [[nodiscard]] double vertical_N(int foot, double u) const;       // ground on foot, up positive

 private:
  struct Foot {
    std::vector<haptics::Wrench> h;  // n_ samples from loop time offset_s
    std::vector<double> vert;
    double offset_s{0.0};  // loop time of h[0]
    double on_s{0.0};      // stance start, loop time in [0, T)
    double stance_s{0.0};
  };
  GaitSource() = default;
  [[nodiscard]] static std::size_t idx(int foot) { return foot == 0 ? 0U : 1U; }
  [[nodiscard]] double wrap(double u) const;
  // Index and fraction into foot f's table at loop time u.
  void locate(int foot, double u, std::size_t& i0, std::size_t& i1, double& frac) const;

  std::array<Foot, 2> foot_{};
  std::size_t n_{0};
  double dt_s_{0.01};
  double period_s_{1.0};
  double speed_m_s_{0.0};
  double body_mass_kg_{67.0};
};

}  // namespace cdli::sim
