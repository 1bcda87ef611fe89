// SPDX-License-Identifier: Apache-2.0
#include "cdli/mechanics/geometry.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <Eigen/Eigenvalues>

#include "cdli/mechanics/kinematics.hpp"

namespace cdli::mech {

namespace {

// Everything below reports by throwing ConfigError; load_machine_text turns it into the message.
struct ConfigError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

enum class Dim { Length, Angle, Force, Mass, Inertia, Moment, LinAcc, AngAcc, AngVel, Time, Ratio };

const char* dim_name(Dim d) {
  switch (d) {
    case Dim::Length:
      return "a length";
    case Dim::Angle:
      return "an angle";
    case Dim::Force:
      return "a force";
    case Dim::Mass:
      return "a mass";
    case Dim::Inertia:
      return "an inertia";
    case Dim::Moment:
      return "a moment";
    case Dim::LinAcc:
      return "an acceleration";
    case Dim::AngAcc:
      return "an angular acceleration";
    case Dim::AngVel:
      return "an angular velocity";
    case Dim::Time:
      return "a time";
    case Dim::Ratio:
      return "a plain number";
  }
  return "?";
}

// Factor from `unit` to the SI unit of `d`; angles go to radians. Returns 0 if it does not fit.
double unit_factor(Dim d, const std::string& unit) {
  struct U {
    Dim d;
    const char* name;
    double f;
  };
  static const U table[] = {
      {Dim::Length, "m", 1.0},         {Dim::Length, "cm", 0.01},   {Dim::Length, "mm", 1e-3},
      {Dim::Angle, "deg", M_PI / 180}, {Dim::Angle, "rad", 1.0},    {Dim::Force, "N", 1.0},
      {Dim::Force, "kN", 1e3},         {Dim::Mass, "kg", 1.0},      {Dim::Mass, "g", 1e-3},
      {Dim::Inertia, "kg*m^2", 1.0},   {Dim::Inertia, "kgm2", 1.0}, {Dim::Moment, "N*m", 1.0},
      {Dim::Moment, "Nm", 1.0},        {Dim::LinAcc, "m/s^2", 1.0}, {Dim::LinAcc, "g0", kGravity_m_s2},
      {Dim::AngAcc, "rad/s^2", 1.0},   {Dim::AngVel, "rad/s", 1.0}, {Dim::AngVel, "deg/s", M_PI / 180},
      {Dim::Time, "s", 1.0},           {Dim::Time, "ms", 1e-3},
  };
  for (const U& u : table) {
    if (u.d == d && unit == u.name) return u.f;
  }
  return 0.0;
}

class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void fail(const std::string& field, const std::string& what) const {
    throw ConfigError(source_ + ": " + field + ": " + what);
  }

  YAML::Node child(const YAML::Node& n, const std::string& path, const char* key) const {
    const std::string field = path.empty() ? key : path + "." + key;
    if (!n.IsMap()) fail(path.empty() ? "<top>" : path, "expected a mapping");
    YAML::Node c = n[key];
    if (!c.IsDefined() || c.IsNull()) fail(field, "missing");
    return c;
  }

  // A scalar as a bare number in the field's default unit, or "value unit" (e.g. "30 N").
  double scalar(const YAML::Node& n, const std::string& field, Dim d, double default_factor) const {
    if (!n.IsScalar()) fail(field, "expected a number");
    const std::string& s = n.Scalar();
    std::istringstream in(s);
    double v = 0.0;
    if (!(in >> v)) fail(field, "'" + s + "' is not a number");
    std::string unit;
    in >> unit;
    std::string rest;
    if (in >> rest) fail(field, "'" + s + "': expected 'number [unit]'");
    double f = default_factor;
    if (!unit.empty()) {
      f = unit_factor(d, unit);
      if (f == 0.0) fail(field, "unit '" + unit + "' is not " + dim_name(d));
    }
    if (!std::isfinite(v)) fail(field, "not finite");
    return v * f;
  }

  double num(const YAML::Node& parent, const std::string& path, const char* key, Dim d, double lo, double hi,
             double default_factor = 1.0) const {
    const std::string field = path.empty() ? key : path + "." + key;
    const double v = scalar(child(parent, path, key), field, d, default_factor);
    if (v < lo || v > hi) {
      std::ostringstream m;
      m << "value " << v / default_factor << " outside [" << lo / default_factor << ", " << hi / default_factor
        << "] (wrong unit?)";
      fail(field, m.str());
    }
    return v;
  }

  Vec3 vec3(const YAML::Node& parent, const std::string& path, const char* key, Dim d, double lo, double hi,
            double default_factor = 1.0) const {
    const std::string field = path.empty() ? key : path + "." + key;
    const YAML::Node n = child(parent, path, key);
    if (!n.IsSequence() || n.size() != 3) fail(field, "expected a list of 3 numbers");
    Vec3 v;
    for (int i = 0; i < 3; ++i) {
      const std::string f = field + "[" + std::to_string(i) + "]";
      v[i] = scalar(n[static_cast<std::size_t>(i)], f, d, default_factor);
      if (v[i] < lo || v[i] > hi) {
        std::ostringstream m;
        m << "value " << v[i] / default_factor << " outside [" << lo / default_factor << ", " << hi / default_factor
          << "] (wrong unit?)";
        fail(f, m.str());
      }
    }
    return v;
  }

  std::pair<double, double> range(const YAML::Node& parent, const std::string& path, const char* key, double lo,
                                  double hi) const {
    const std::string field = path + "." + key;
    const YAML::Node n = child(parent, path, key);
    if (!n.IsSequence() || n.size() != 2) fail(field, "expected [min, max]");
    const double a = scalar(n[0], field + "[0]", Dim::Length, 1.0);
    const double b = scalar(n[1], field + "[1]", Dim::Length, 1.0);
    if (!(a < b)) fail(field, "min must be below max");
    if (a < lo || b > hi) fail(field, "outside the frame");
    return {a, b};
  }

  Aabb box(const YAML::Node& parent, const std::string& path, const char* key) const {
    const std::string field = path + "." + key;
    const YAML::Node n = child(parent, path, key);
    Aabb b{vec3(n, field, "lo", Dim::Length, -1.0, 1.0), vec3(n, field, "hi", Dim::Length, -1.0, 1.0)};
    if ((b.hi - b.lo).minCoeff() <= 0.0) fail(field, "lo must be below hi on every axis");
    return b;
  }

  const std::string& source() const { return source_; }

 private:
  std::string source_;
};

Mat3 rpy_deg(const Vec3& deg) {
  return rpy_to_matrix(deg.x() * M_PI / 180, deg.y() * M_PI / 180, deg.z() * M_PI / 180);
}

bool inside(const Vec3& v, const Vec3& lo, const Vec3& hi, double tol) {
  return (v.array() >= lo.array() - tol).all() && (v.array() <= hi.array() + tol).all();
}

PlatformModel read_platform(const Reader& r, const YAML::Node& n, const std::string& path, const Machine& m) {
  PlatformModel p;
  const YAML::Node name = r.child(n, path, "name");
  p.name = name.as<std::string>();
  const std::string side = r.child(n, path, "side").as<std::string>();
  if (side == "left") {
    p.side = 1.0;
  } else if (side == "right") {
    p.side = -1.0;
  } else {
    r.fail(path + ".side", "expected 'left' or 'right'");
  }
  p.mass_kg = r.num(n, path, "mass_kg", Dim::Mass, 0.1, 50.0);
  const Vec3 inertia = r.vec3(n, path, "inertia_cm_kgm2", Dim::Inertia, 1e-6, 10.0);
  p.inertia_cm_PF = inertia.asDiagonal();
  if (inertia.x() > inertia.y() + inertia.z() || inertia.y() > inertia.x() + inertia.z() ||
      inertia.z() > inertia.x() + inertia.y()) {
    r.fail(path + ".inertia_cm_kgm2", "violates the triangle inequality of principal moments");
  }
  p.com_PF = r.vec3(n, path, "com_PF_m", Dim::Length, -0.5, 0.5);
  p.ft_origin_PF = r.vec3(n, path, "ft_origin_PF_m", Dim::Length, -0.5, 0.5);
  p.ft_rot_PF = rpy_deg(r.vec3(n, path, "ft_rpy_deg", Dim::Angle, -M_PI, M_PI, M_PI / 180) * (180 / M_PI));
  p.imu_PF = r.vec3(n, path, "imu_PF_m", Dim::Length, -0.5, 0.5);
  p.imu_rot_PF = rpy_deg(r.vec3(n, path, "imu_rpy_deg", Dim::Angle, -M_PI, M_PI, M_PI / 180) * (180 / M_PI));
  p.body_PF = r.box(n, path, "body_PF_m");
  p.foot_PF = r.box(n, path, "foot_PF_m");
  const Aabb bounds = p.bounds_PF();
  if (!inside(p.com_PF, bounds.lo, bounds.hi, 1e-9)) r.fail(path + ".com_PF_m", "outside the platform's body");
  if (!inside(p.imu_PF, bounds.lo, bounds.hi, 1e-9)) r.fail(path + ".imu_PF_m", "outside the platform's body");

  const std::string wp = path + ".workspace";
  const YAML::Node w = r.child(n, path, "workspace");
  const Vec3 half = m.frame_size_m / 2;
  const auto x = r.range(w, wp, "x_m", -half.x(), half.x());
  const auto y = r.range(w, wp, "y_m", -half.y(), half.y());
  const auto z = r.range(w, wp, "z_m", 0.0, m.frame_size_m.z());
  p.ws = Aabb{Vec3(x.first, y.first, z.first), Vec3(x.second, y.second, z.second)};
  p.ws_tilt_rad = r.num(w, wp, "tilt_deg", Dim::Angle, 0.0, 45.0 * M_PI / 180, M_PI / 180);

  const YAML::Node h = r.child(n, path, "home");
  p.home.p = r.vec3(h, path + ".home", "p_m", Dim::Length, -half.maxCoeff(), half.maxCoeff() * 2);
  if (!inside(p.home.p, p.ws.lo, p.ws.hi, 1e-9)) r.fail(path + ".home.p_m", "outside the workspace");
  p.home.Q = rpy_deg(r.vec3(h, path + ".home", "rpy_deg", Dim::Angle, -p.ws_tilt_rad, p.ws_tilt_rad, M_PI / 180) *
                     (180 / M_PI));

  const std::string cp = path + ".cables";
  const YAML::Node cables = r.child(n, path, "cables");
  if (!cables.IsSequence() || cables.size() != static_cast<std::size_t>(kCables)) {
    r.fail(cp, "expected exactly " + std::to_string(kCables) + " cables");
  }
  for (int i = 0; i < kCables; ++i) {
    const std::string ci = cp + "[" + std::to_string(i) + "]";
    const YAML::Node c = cables[static_cast<std::size_t>(i)];
    p.anchor[static_cast<std::size_t>(i)] = r.vec3(c, ci, "anchor_m", Dim::Length, -10.0, 10.0);
    p.attach_PF[static_cast<std::size_t>(i)] = r.vec3(c, ci, "attach_PF_m", Dim::Length, -0.5, 0.5);
    const Vec3 flo(-half.x(), -half.y(), 0.0);
    if (!inside(p.anchor[static_cast<std::size_t>(i)], flo, Vec3(half.x(), half.y(), m.frame_size_m.z()), 1e-9)) {
      r.fail(ci + ".anchor_m", "outside the frame");
    }
    if (!inside(p.attach_PF[static_cast<std::size_t>(i)], bounds.lo, bounds.hi, 1e-9)) {
      r.fail(ci + ".attach_PF_m", "outside the platform's bounding box");
    }
    for (int j = 0; j < i; ++j) {
      if ((p.anchor[static_cast<std::size_t>(i)] - p.anchor[static_cast<std::size_t>(j)]).norm() < 0.02) {
        r.fail(ci + ".anchor_m", "within 2 cm of cable " + std::to_string(j) + "'s anchor");
      }
      if ((p.attach_PF[static_cast<std::size_t>(i)] - p.attach_PF[static_cast<std::size_t>(j)]).norm() < 0.005) {
        r.fail(ci + ".attach_PF_m", "within 5 mm of cable " + std::to_string(j) + "'s attachment");
      }
    }
  }
  // An impossible geometry: the cables must span all 6 DOF at the workspace centre and at home.
  for (const Pose& pose : {p.home, Pose{(p.ws.lo + p.ws.hi) / 2, Mat3::Identity()}}) {
    Kinematics k;
    ikp(p, pose, k);
    Eigen::JacobiSVD<WrenchMatrix> svd(k.W_cm);
    const auto& s = svd.singularValues();
    if (s(5) < 1e-3 * s(0)) r.fail(cp, "the wrench matrix is rank-deficient (the cables do not span 6 DOF)");
  }
  return p;
}

void read_machine(const Reader& r, const YAML::Node& root, Machine& m) {
  if (!root.IsMap()) r.fail("<top>", "expected a mapping");
  m.frame_size_m = r.vec3(r.child(root, "", "frame"), "frame", "size_m", Dim::Length, 0.5, 30.0);
  const YAML::Node t = r.child(root, "", "tension");
  m.tension_min_N = r.num(t, "tension", "min_N", Dim::Force, 0.0, 1e5);
  m.tension_max_N = r.num(t, "tension", "max_N", Dim::Force, 0.0, 1e5);
  if (m.tension_max_N <= m.tension_min_N) r.fail("tension.max_N", "must exceed tension.min_N");

  const YAML::Node rl = r.child(root, "", "reel");
  m.reel.drum_radius_m = r.num(rl, "reel", "drum_radius_m", Dim::Length, 1e-3, 0.5);
  m.reel.gear_ratio = r.num(rl, "reel", "gear_ratio", Dim::Ratio, 1.0, 200.0);
  m.reel.gear_efficiency = r.num(rl, "reel", "gear_efficiency", Dim::Ratio, 0.1, 1.0);
  m.reel.encoder_counts_per_rev = r.num(rl, "reel", "encoder_counts_per_rev", Dim::Ratio, 4.0, 1e8);
  m.reel.drum_inertia_kgm2 = r.num(rl, "reel", "drum_inertia_kgm2", Dim::Inertia, 0.0, 10.0);
  m.reel.max_cable_speed_m_s = r.num(rl, "reel", "max_cable_speed_m_s", Dim::Ratio, 0.01, 100.0);
  m.reel.cable_EA_N = r.num(rl, "reel", "cable_EA_N", Dim::Force, 1.0, 1e9);
  m.reel.damping_s = r.num(rl, "reel", "damping_s", Dim::Time, 0.0, 1.0);

  const YAML::Node w = r.child(root, "", "walker");
  WalkerModel& wk = m.walker;
  wk.design_mass_kg = r.num(w, "walker", "design_mass_kg", Dim::Mass, 10.0, 300.0);
  wk.vertical_bw = r.num(w, "walker", "vertical_bw", Dim::Ratio, 0.0, 5.0);
  wk.lift_bw = r.num(w, "walker", "lift_bw", Dim::Ratio, 0.0, 1.0);
  wk.shear_bw = r.num(w, "walker", "shear_bw", Dim::Ratio, 0.0, 2.0);
  wk.cop_x_m = r.num(w, "walker", "cop_x_m", Dim::Length, 0.0, 0.5);
  wk.cop_y_m = r.num(w, "walker", "cop_y_m", Dim::Length, 0.0, 0.5);
  wk.free_moment_Nm = r.num(w, "walker", "free_moment_Nm", Dim::Moment, 0.0, 1000.0);
  wk.leg_radius_m = r.num(w, "walker", "leg_radius_m", Dim::Length, 0.0, 0.5);
  wk.ankle_height_m = r.num(w, "walker", "ankle_height_m", Dim::Length, 0.0, 0.5);
  wk.hip_height_m = r.num(w, "walker", "hip_height_m", Dim::Length, 0.2, 2.0);
  wk.hip_height_min_m = r.num(w, "walker", "hip_height_min_m", Dim::Length, 0.2, 2.0);
  if (wk.hip_height_min_m > wk.hip_height_m) r.fail("walker.hip_height_min_m", "exceeds walker.hip_height_m");
  wk.hip_half_width_m = r.num(w, "walker", "hip_half_width_m", Dim::Length, 0.0, 0.5);
  wk.hip_reach_x_m = r.num(w, "walker", "hip_reach_x_m", Dim::Length, 0.0, 1.5);
  wk.max_lin_acc_m_s2 = r.vec3(w, "walker", "max_lin_acc_m_s2", Dim::LinAcc, 0.0, 500.0);
  wk.max_ang_acc_rad_s2 = r.num(w, "walker", "max_ang_acc_rad_s2", Dim::AngAcc, 0.0, 1e4);
  wk.max_ang_vel_rad_s = r.num(w, "walker", "max_ang_vel_rad_s", Dim::AngVel, 0.0, 100.0);

  const YAML::Node c = r.child(root, "", "clearance");
  m.min_platform_gap_m = r.num(c, "clearance", "platform_gap_m", Dim::Length, 0.0, 1.0);
  m.cable_clearance_m = r.num(c, "clearance", "cable_m", Dim::Length, 0.0, 0.5);

  const YAML::Node ps = r.child(root, "", "platforms");
  if (!ps.IsSequence() || ps.size() != 2) r.fail("platforms", "expected exactly 2 platforms (left, right)");
  for (std::size_t i = 0; i < 2; ++i) {
    m.platform[i] = read_platform(r, ps[i], "platforms[" + std::to_string(i) + "]", m);
  }
  if (m.platform[0].side < 0 || m.platform[1].side > 0) r.fail("platforms", "expected the left one first");
}

}  // namespace

std::string load_machine_text(const std::string& yaml_text, Machine& out, const std::string& source_name) {
  try {
    const Reader r(source_name);
    const YAML::Node root = YAML::Load(yaml_text);
    Machine m;
    read_machine(r, root, m);
    out = m;
    return {};
  } catch (const ConfigError& e) {
    return e.what();
  } catch (const YAML::Exception& e) {
    return source_name + ": YAML: " + e.what();
  }
}

std::string load_machine_file(const std::string& path, Machine& out) {
  std::ifstream in(path);
  if (!in) return path + ": cannot open";
  std::stringstream ss;
  ss << in.rdbuf();
  const auto slash = path.rfind('/');
  return load_machine_text(ss.str(), out, slash == std::string::npos ? path : path.substr(slash + 1));
}

std::string default_config_path() {
  return CDLI_MECH_DEFAULT_CONFIG;
}

}  // namespace cdli::mech
