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
//  - where the vertical force is below `cop_min_force_N`, the CoP is meaningless (real files hold
//    large junk values there): the last good CoP in the foot frame is held (the first good one
//    before it appears). A CoP farther than `cop_outlier_m` from its stance's median CoP is junk
//    too, whatever the force, so a junk value never reaches the moment r x F;
//  - scaling: forces and moments by target/subject mass (geometry unchanged);
//  - resampling: a box filter one output period wide, then sampling at `rate_hz`; where the box
//    holds no input sample (a file slower than rate_hz) the two neighbours are interpolated.
// Columns: given (FootColumns), read from a column map file (load_column_map), or detected among
// the common OpenSim schemes (detect_columns). docs/gait.md has the format and every option.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "cdli/haptics/types.hpp"

namespace cdli::haptics::gait {

struct MotTable {
  std::string source;  // the file name, for messages
  std::vector<std::string> names;
  std::vector<std::vector<double>> columns;  // columns[c][row]
  std::vector<int> line_of_row;              // the file line of each data row
  int header_rows{-1};                       // nRows= from the header, -1 if absent
  bool in_degrees{false};
  // A subject mass header key (mass, mass_kg, subject_mass, subject_mass_kg, body_mass,
  // body_mass_kg; case-insensitive), when the file has one.
  std::optional<double> header_mass_kg;
  [[nodiscard]] int find(const std::string& name) const;
  [[nodiscard]] int find_nocase(const std::string& name) const;
  // "name:line" of data row `row` (0-based), for messages.
  [[nodiscard]] std::string where(std::size_t row) const;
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

// Both feet's columns ([0] left, [1] right) among the common OpenSim schemes (case-insensitive):
//   ground_force_vx / 1_ground_force_vx (right / left, this file's; ground_torque_x, 1_...),
//   r_ground_force_vx / l_ground_force_vx (also R_, L_, right_, left_),
//   ground_force_r_vx / ground_force_l_vx (ground_torque_r_x),
//   calcn_r_force_vx / calcn_l_force_vx (calcn_r_force_px, calcn_r_torque_x).
// The first scheme whose 19 columns are all present wins. None: nullopt and an error that lists
// the columns found.
std::optional<std::array<FootColumns, 2>> detect_columns(const MotTable& table, std::string& error);

// A column map: one `key = value` per line, '#' comments, keys time, left.force, left.cop,
// left.torque, right.force, right.cop, right.torque (three column names each). Errors name the
// line. Keys not given keep this file's defaults.
std::optional<std::array<FootColumns, 2>> parse_column_map(const std::string& text, const std::string& name,
                                                           std::string& error);
std::optional<std::array<FootColumns, 2>> load_column_map(const std::string& path, std::string& error);

struct GaitConfig {
  double subject_mass_kg{72.6};  // the recorded subject (this file's), unless the header says
  bool use_header_mass{true};    // a header mass key wins over subject_mass_kg
  double target_mass_kg{67.0};
  double rate_hz{100.0};
  double cop_min_force_N{20.0};          // on the file's (unscaled) vertical force
  double stance_force_N{20.0};           // on the scaled vertical force
  double cop_outlier_m{0.5};             // CoP farther from its stance's median: junk, held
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
  double subject_mass_kg{0.0};  // the mass the scale was taken from
  int cop_rejected{0};          // samples whose CoP was held (low force or outlier) in stance
};

// Errors name the file and line (time not increasing) or list the columns found (a missing one).
std::optional<Gait> convert(const MotTable& table, const FootColumns& cols, const GaitConfig& cfg, std::string& error);

}  // namespace cdli::haptics::gait
