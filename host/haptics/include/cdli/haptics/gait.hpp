// SPDX-License-Identifier: Apache-2.0
#pragma once
// OpenSim .mot ground-reaction files: the loader, and the converter to the action wrench h_a the
// platform's F/T sensor would read. Not on the 1 kHz path (it allocates); the simulator reuses it.
//
// Conversion, per foot (all of it configurable in GaitConfig):
//  - axes: the file's ground frame is x forward, y up, z lateral (to the right); G_PF is x
//    forward, y left, z up: (x, y, z)_PF = (x, -z, y)_file;
//  - sign: the file gives the ground's reaction on the foot; h_a is the foot's action on the
//    platform, its negative;
//  - moments: the file's torque acts at the centre of pressure (CoP); h_a's moment is taken
//    about the F/T origin, placed at mid-foot on the floor and fixed to the foot during each
//    stance. "Mid-foot" is the middle of the CoP's excursion along the foot over that stance,
//    laterally the mean CoP. If the file was recorded on a treadmill (this one was: the heel
//    strikes land at the same place and the CoP runs 0.55 m backwards during a stance), the foot
//    moves back with the belt, so the origin moves with it at the belt speed, configured or
//    estimated per stance from the last part of the stance where the CoP rests under the
//    forefoot;
//  - where the vertical force is below `cop_min_force_N`, the CoP is meaningless: the last good
//    CoP in the foot frame is held (the first good one before it appears);
//  - scaling: forces and moments by target/subject mass (geometry unchanged);
//  - resampling: a box filter one output period wide, then sampling at `rate_hz`.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "cdli/haptics/types.hpp"

namespace cdli::haptics::gait {

struct MotTable {
  std::vector<std::string> names;
  std::vector<std::vector<double>> columns;  // columns[c][row]
  int header_rows{-1};                       // nRows= from the header, -1 if absent
  bool in_degrees{false};
  [[nodiscard]] int find(const std::string& name) const;
  [[nodiscard]] std::size_t rows() const { return columns.empty() ? 0 : columns[0].size(); }
};

// Loads a .mot (or .sto) file. On error, returns nullopt and sets `error` to a message naming
// the file and line.
std::optional<MotTable> load_mot(const std::string& path, std::string& error);
std::optional<MotTable> parse_mot(const std::string& text, const std::string& name, std::string& error);

struct FootColumns {
  std::string time{"time"};
  std::array<std::string, 3> force{"ground_force_vx", "ground_force_vy", "ground_force_vz"};
  std::array<std::string, 3> cop{"ground_force_px", "ground_force_py", "ground_force_pz"};
  std::array<std::string, 3> torque{"ground_torque_x", "ground_torque_y", "ground_torque_z"};
};
// This file's layout: no prefix for the right foot (calcn_r), "1_" for the left (calcn_l).
FootColumns right_foot_columns();
FootColumns left_foot_columns();

struct GaitConfig {
  double subject_mass_kg{72.6};
  double target_mass_kg{67.0};
  double rate_hz{100.0};
  double cop_min_force_N{20.0};          // on the file's (unscaled) vertical force
  double stance_force_N{20.0};           // on the scaled vertical force
  std::optional<double> belt_speed_m_s;  // nullopt: estimate per stance; 0 for overground data
  double belt_window{0.2};               // last fraction of the stance used for the estimate
  // file frame -> G_PF (the y-up to z-up rotation above).
  Mat3 file_to_PF{(Mat3() << 1, 0, 0, 0, 0, -1, 0, 1, 0).finished()};
};

struct Stance {
  double t0_s{0.0};
  double t1_s{0.0};
  double belt_speed_m_s{0.0};
  Vec3 origin_file_t0{Vec3::Zero()};  // F/T origin at t0, in the file's frame
  double cop_range_m{0.0};            // the CoP's excursion along the foot
};

struct GaitSample {
  double t_s{0.0};
  Wrench h_a_PF{Wrench::Zero()};  // foot on platform, about the F/T origin, scaled
  Vec3 cop_PF{Vec3::Zero()};      // relative to the F/T origin
  double vertical_N{0.0};         // the file's vertical force, scaled (positive up on the foot)
  bool stance{false};
  int stance_index{-1};
};

struct Gait {
  std::vector<GaitSample> samples;
  std::vector<Stance> stances;
  double scale{1.0};
};

std::optional<Gait> convert(const MotTable& table, const FootColumns& cols, const GaitConfig& cfg, std::string& error);

}  // namespace cdli::haptics::gait
