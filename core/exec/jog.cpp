#include "core/exec/jog.hpp"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <map>

#include "core/collision/collision_world.hpp"
#include "core/common/error.hpp"
#include "core/common/format.hpp"
#include "core/exec/simulated_robot.hpp"
#include "core/planning/motion_planner.hpp"
#include "core/robot/gripper.hpp"

namespace handey {
namespace {

constexpr double kPi = 3.14159265358979323846;
// The segment of a step is checked every this much travel of any point (m): between two
// checked samples the clearance can dip by at most half of it.
constexpr double kSampleTravel = 0.002;
// Bisections that find the last safe fraction of a step (2^-7 of it: well under 0.1 mm for a
// control step).
constexpr int kBisections = 7;
// Joint jogs near a limit still creep this fast (share of the command) so the limit is reached.
constexpr double kLimitCreep = 0.1;
// A deviation of the achieved tool motion above this share is said in the reason.
constexpr double kDeviationWorthSaying = 0.05;

using Twist = Eigen::Matrix<double, 6, 1>;

std::string percent(double share) { return fixed(std::round(share * 100.0), 0) + " %"; }
std::string degrees(double rad) { return fixed(rad * 180.0 / kPi, 1) + " deg"; }

Eigen::Matrix3d skew(const Eigen::Vector3d& r) {
  Eigen::Matrix3d s;
  s << 0, -r.z(), r.y(), r.z(), 0, -r.x(), -r.y(), r.x(), 0;
  return s;
}

void checkDt(double dt) {
  if (!(dt > 0) || !std::isfinite(dt)) {
    throw InputError("", "dt", "must be a positive finite number of seconds, not " + fixed(dt, 6));
  }
}

// The Jacobian of a point fixed to the tool link (the tool link's, its linear rows moved by
// the lever arm of the rotation).
Eigen::MatrixXd pointJacobian(const ArmModel& arm, const Eigen::VectorXd& q,
                              const Pose& point_in_tool) {
  Eigen::MatrixXd jac = arm.jacobian(q);
  const Pose tool = arm.toolPose(q);
  const Eigen::Vector3d lever = tool.linear() * point_in_tool.translation();
  jac.topRows(3) -= skew(lever) * jac.bottomRows(3);
  return jac;
}

double smallestSingularValue(const Eigen::MatrixXd& jac) {
  if (jac.cols() < jac.rows()) return 0.0;
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(jac);
  return svd.singularValues()(svd.singularValues().size() - 1);
}

// What a configuration is near: the safety measure of a step's samples.
struct Probe {
  double clearance = 0.0;  // to modelled bodies (0 in contact), capped
  std::pair<std::string, std::string> nearest;
  bool contact = false;  // with any modelled body, approach bodies included
  std::pair<std::string, std::string> contact_pair;
  bool self = false;  // links, gripper and held part among themselves
  std::pair<std::string, std::string> self_pair;
};

}  // namespace

const char* toString(JogResult::Status status) {
  switch (status) {
    case JogResult::Status::Moved:
      return "moved";
    case JogResult::Status::Slowed:
      return "slowed";
    case JogResult::Status::Stopped:
      return "stopped";
  }
  return "?";
}

std::optional<JogFrame> jogFrameFromString(const std::string& text) {
  if (text == "tool") return JogFrame::Tool;
  if (text == "world") return JogFrame::World;
  return std::nullopt;
}

static SimulatedRobotOptions robotOptions(const WorkcellPtr& model) {
  SimulatedRobotOptions options;
  options.model = model;
  return options;
}

struct Jogger::Impl {
  WorkcellPtr model;
  SimulatedRobot robot;  // the model: held part follows, released parts stay
  CollisionWorld world;  // the modelled cell, parts where the model has them
  Eigen::VectorXd vmax;
  Pose point_in_tool;  // the jogged tool point: the grip point
  std::map<std::string, Pose> part_poses;

  Impl(const Scene& scene, const WorkcellPtr& hint)
      : model(Workcell::forScene(scene, hint)),
        robot(scene, robotOptions(model)),
        world(model->in(model->stateOf(scene), model->collision())),
        vmax(velocityLimits(world.arm())),
        point_in_tool(world.gripper().gripPointInTool()) {
    for (const Body& b : scene.bodies()) {
      if (b.role == BodyRole::Part) part_poses[b.name] = b.pose;
    }
  }

  std::optional<HeldPart> held() const {
    const Scene& m = robot.world();
    if (!m.held()) return std::nullopt;
    return HeldPart{*m.held(), m.heldInTool()};
  }

  // The collision world's parts where the model has them (after a release).
  void syncParts() {
    const Scene& m = robot.world();
    for (const Body& b : m.bodies()) {
      if (b.role != BodyRole::Part || m.held() == b.name) continue;
      Pose& was = part_poses[b.name];
      if (!was.isApprox(b.pose, 1e-12)) {
        was = b.pose;
        world.setBodyPose(b.name, b.pose);
      }
    }
  }

  Probe probe(const Eigen::VectorXd& q, const JogOptions& options) const {
    const std::optional<HeldPart> held_part = held();
    const double opening = robot.currentOpening();
    Probe p;
    CollisionQuery near;
    near.self = false;
    near.want_clearance = true;
    near.clearance_limit = options.clearance_limit;
    for (const std::string& name : options.approach_bodies) {
      if (!held_part || held_part->name != name) near.ignore_bodies.push_back(name);
    }
    const CollisionReport r = world.check(q, opening, held_part, near);
    p.clearance = r.clearance;
    p.nearest = r.closest_pair;
    p.contact = r.collision;
    if (r.collision && !r.pairs.empty()) p.contact_pair = r.pairs.front();
    if (!near.ignore_bodies.empty()) {
      CollisionQuery touch;
      touch.self = false;
      const CollisionReport t = world.check(q, opening, held_part, touch);
      if (t.collision) {
        p.contact = true;
        if (!t.pairs.empty()) p.contact_pair = t.pairs.front();
      }
    }
    CollisionQuery self;
    self.environment = false;
    const CollisionReport s = world.check(q, opening, held_part, self);
    p.self = s.collision;
    if (s.collision && !s.pairs.empty()) p.self_pair = s.pairs.front();
    return p;
  }

  // The part both fingers touch at `opening` (nothing held), or "".
  std::string between(double opening) const {
    CollisionQuery query;
    query.all_pairs = true;
    query.self = false;
    const CollisionReport r = world.check(robot.currentJoints(), opening, std::nullopt, query);
    std::map<std::string, int> touched;  // part -> bit 1 left, bit 2 right
    for (const auto& [a, b] : r.pairs) {
      const bool left = a == Gripper::kBoxNames[Gripper::kFingerLeft];
      const bool right = a == Gripper::kBoxNames[Gripper::kFingerRight];
      if (!left && !right) continue;
      const Body* body = robot.world().findBody(b);
      if (body == nullptr || body->role != BodyRole::Part) continue;
      touched[b] |= left ? 1 : 2;
    }
    for (const auto& [name, bits] : touched) {
      if (bits == 3) return name;
    }
    return "";
  }
};

Jogger::Jogger(const Scene& scene, const JogOptions& options) : options_(options) {
  const auto positive = [](double v, const char* field) {
    if (!(v > 0) || !std::isfinite(v)) {
      throw InputError("", std::string("jog options.") + field,
                       "must be a positive finite number, not " + fixed(v, 6));
    }
  };
  positive(options.stop_distance, "stop_distance");
  positive(options.clearance_limit, "clearance_limit");
  positive(options.singularity_threshold, "singularity_threshold");
  positive(options.max_damping, "max_damping");
  positive(options.joint_limit_margin, "joint_limit_margin");
  if (!(options.min_speed_scale > 0 && options.min_speed_scale <= 1)) {
    throw InputError("", "jog options.min_speed_scale", "must be in (0, 1]");
  }
  if (options.clearance_limit < options.stop_distance) {
    throw InputError(
        "", "jog options.clearance_limit",
        "must not be below the stop distance (" + fixed(options.stop_distance * 1000, 1) + " mm)");
  }
  impl_ = std::make_unique<Impl>(scene, options.model);
  for (const std::string& name : options.approach_bodies) {
    if (scene.findBody(name) == nullptr) {
      throw InputError(scene.source, "jog options.approach_bodies", "unknown body '" + name + "'");
    }
  }
}

Jogger::~Jogger() = default;

void Jogger::moveModelTo(const Eigen::VectorXd& q) {
  const ArmModel& arm = impl_->world.arm();
  if (q.size() != arm.dof() || !q.allFinite() || !arm.withinLimits(q, 1e-9)) {
    throw InputError("", "q",
                     "the reported joints need " + std::to_string(arm.dof()) +
                         " finite values inside the joint limits");
  }
  impl_->robot.moveJoints({impl_->robot.currentJoints(), q}, {0.0, 0.0});
}

Eigen::VectorXd Jogger::q() const { return impl_->robot.currentJoints(); }
double Jogger::opening() const { return impl_->robot.currentOpening(); }
const Scene& Jogger::world() const { return impl_->robot.world(); }

JogResult Jogger::current() const {
  const Impl& m = *impl_;
  JogResult r;
  r.q = m.robot.currentJoints();
  const Probe p = m.probe(r.q, options_);
  r.clearance = p.clearance;
  r.nearest = p.nearest;
  r.tool_pose = m.world.arm().toolPose(r.q);
  r.tool_point = r.tool_pose * m.point_in_tool;
  r.sigma_min = smallestSingularValue(pointJacobian(m.world.arm(), r.q, m.point_in_tool));
  r.held = m.robot.world().held();
  return r;
}

JogResult Jogger::jogJoint(const std::string& joint, double speed, double dt) {
  const ArmModel& arm = impl_->world.arm();
  int index = arm.jointIndex(joint);
  if (index < 0 && joint.rfind("joint ", 0) == 0) {
    const std::string digits = joint.substr(6);
    if (!digits.empty() && digits.find_first_not_of("0123456789") == std::string::npos &&
        digits.size() < 4) {
      index = std::stoi(digits) - 1;
      if (index >= arm.dof()) index = -1;
    }
  }
  if (index < 0) {
    std::string names;
    for (const Joint& j : arm.joints()) names += (names.empty() ? "" : ", ") + j.name;
    throw InputError("", "joint",
                     "unknown joint '" + joint + "' (joints: " + names +
                         ", or 'joint 1' to 'joint " + std::to_string(arm.dof()) + "')");
  }
  return jogJoint(index, speed, dt);
}

JogResult Jogger::jogJoint(int joint, double speed, double dt) {
  const ArmModel& arm = impl_->world.arm();
  if (joint < 0 || joint >= arm.dof()) {
    throw InputError("", "joint",
                     "unknown joint index " + std::to_string(joint) + " (the arm has joints 0 to " +
                         std::to_string(arm.dof() - 1) + ")");
  }
  if (!std::isfinite(speed) || speed < -1.0 || speed > 1.0) {
    throw InputError(
        "", "speed",
        "must be a share of the joint's velocity limit in [-1, 1], not " + fixed(speed, 6));
  }
  checkDt(dt);
  const Eigen::VectorXd q = impl_->robot.currentJoints();
  const Joint& jd = arm.joints()[static_cast<std::size_t>(joint)];
  const std::string name = "joint " + std::to_string(joint + 1);
  double step = speed * impl_->vmax(joint) * dt;
  Eigen::VectorXd dq = Eigen::VectorXd::Zero(arm.dof());
  if (step == 0.0) return take(dq, 1.0, "", dt, nullptr);
  const bool up = step > 0;
  const double room = up ? jd.upper - q(joint) : q(joint) - jd.lower;
  const std::string side = up ? "upper" : "lower";
  const double limit = up ? jd.upper : jd.lower;
  double scale = 1.0;
  std::string reason;
  if (room <= 1e-12) {
    return take(dq, 0.0, "stopped: " + name + " at its " + side + " limit (" + degrees(limit) + ")",
                dt, nullptr);
  }
  if (room < options_.joint_limit_margin) {
    scale = std::max(kLimitCreep, room / options_.joint_limit_margin);
    reason = "slowed to " + percent(scale) + ": " + name + " is " + degrees(room) + " from its " +
             side + " limit";
  }
  if (std::abs(step) * scale >= room) {
    scale = room / std::abs(step);
    reason = "stopped: " + name + " reached its " + side + " limit (" + degrees(limit) + ")";
    dq(joint) = up ? room : -room;
    return take(dq, scale, reason, dt, nullptr);
  }
  dq(joint) = step * scale;
  return take(dq, scale, reason, dt, nullptr);
}

JogResult Jogger::jogCartesian(const JogTwist& twist, double dt) {
  if (!twist.linear.allFinite() || !twist.angular.allFinite()) {
    throw InputError("", "twist",
                     "must have 6 finite values (vx, vy, vz in m/s, wx, wy, wz in rad/s)");
  }
  checkDt(dt);
  const Impl& m = *impl_;
  const ArmModel& arm = m.world.arm();
  const int dof = arm.dof();
  const Eigen::VectorXd q = m.robot.currentJoints();
  const Pose tool = arm.toolPose(q);
  const Pose point = tool * m.point_in_tool;
  Twist command;
  if (twist.frame == JogFrame::Tool) {
    command << point.linear() * twist.linear, point.linear() * twist.angular;
  } else {
    command << twist.linear, twist.angular;
  }
  if (command.norm() == 0.0) return take(Eigen::VectorXd::Zero(dof), 1.0, "", dt, &command);

  const Eigen::MatrixXd jac = pointJacobian(arm, q, m.point_in_tool);
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(jac, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd& sigma = svd.singularValues();
  const Eigen::Index rank_slots = sigma.size();
  const double sigma_min = dof >= 6 ? sigma(rank_slots - 1) : 0.0;
  // Damping grows smoothly as sigma_min falls below the threshold (Nakamura and Hanafusa).
  const double eps = options_.singularity_threshold;
  const double ratio = sigma_min / eps;
  const double lambda2 =
      sigma_min < eps ? (1.0 - ratio * ratio) * options_.max_damping * options_.max_damping : 0.0;
  // dq = J^T (J J^T + lambda^2 I)^-1 v, through the SVD.
  Eigen::VectorXd rate = Eigen::VectorXd::Zero(dof);
  for (Eigen::Index i = 0; i < rank_slots; ++i) {
    const double s = sigma(i);
    if (s * s + lambda2 <= 1e-300) continue;
    rate += (s / (s * s + lambda2)) * svd.matrixU().col(i).dot(command) * svd.matrixV().col(i);
  }

  double scale = 1.0;
  std::vector<std::string> why;
  std::string stop;
  if (sigma_min < eps) {
    const double s_sing = std::max(options_.min_speed_scale, ratio);
    scale *= s_sing;
    // The joint motion the tool barely feels says which singularity it is.
    const Eigen::VectorXd null = svd.matrixV().col(rank_slots - 1);
    std::vector<int> joints;
    const double peak = null.cwiseAbs().maxCoeff();
    for (Eigen::Index j = 0; j < null.size(); ++j) {
      if (std::abs(null(j)) > 0.3 * peak) joints.push_back(static_cast<int>(j) + 1);
    }
    std::string kind;
    if (dof == 6 && joints == std::vector<int>{4, 6}) {
      kind = "a wrist singularity (joints 4 and 6 aligned)";
    } else if (dof == 6 && !joints.empty() && joints.front() == 1) {
      kind = "a shoulder singularity (the wrist centre near joint 1's axis)";
    } else if (dof == 6 && std::find(joints.begin(), joints.end(), 3) != joints.end() &&
               std::find(joints.begin(), joints.end(), 4) == joints.end()) {
      kind = "an elbow singularity (the arm stretched or folded)";
    } else {
      std::string list;
      for (int j : joints) list += (list.empty() ? "" : ", ") + std::to_string(j);
      kind = "a singularity (joints " + list + " together barely move the tool)";
    }
    why.push_back("near " + kind);  // sigma_min itself is in the result
  }
  // Velocity limits.
  {
    double s_vel = 1.0;
    int worst = -1;
    for (int j = 0; j < dof; ++j) {
      const double need = std::abs(rate(j)) * scale;
      if (need > m.vmax(j) && m.vmax(j) / need < s_vel) {
        s_vel = m.vmax(j) / need;
        worst = j;
      }
    }
    if (worst >= 0) {
      scale *= s_vel;
      why.push_back("joint " + std::to_string(worst + 1) + " at its velocity limit (" +
                    fixed(m.vmax(worst), 2) + " rad/s)");
    }
  }
  // Joint limits: slowed within the margin, stopped at the limit.
  {
    double s_lim = 1.0;
    std::string near_text;
    double s_cap = 1.0;
    for (int j = 0; j < dof; ++j) {
      const Joint& jd = arm.joints()[static_cast<std::size_t>(j)];
      const double r = rate(j) * scale;
      if (r == 0.0) continue;
      const bool up = r > 0;
      const double room = std::max(0.0, up ? jd.upper - q(j) : q(j) - jd.lower);
      const std::string side = up ? "upper" : "lower";
      if (room < options_.joint_limit_margin) {
        const double s = std::max(options_.min_speed_scale, room / options_.joint_limit_margin);
        if (s < s_lim) {
          s_lim = s;
          near_text = "joint " + std::to_string(j + 1) + " is " + degrees(room) + " from its " +
                      side + " limit";
        }
      }
      const double travel = std::abs(r) * dt;
      if (travel > room && room / travel < s_cap) {
        s_cap = room / travel;
        stop = "joint " + std::to_string(j + 1) + (room <= 1e-12 ? " is at" : " reached") +
               " its " + side + " limit (" + degrees(up ? jd.upper : jd.lower) + ")";
      }
    }
    if (s_lim < 1.0) {
      scale *= s_lim;
      why.push_back(near_text);
      s_cap = std::min(1.0, s_cap / s_lim);
    }
    if (s_cap < 1.0) scale *= s_cap;
  }
  std::string reason;
  if (!stop.empty()) {
    reason = "stopped: " + stop;
  } else if (scale < 1.0 - 1e-9) {
    reason = "slowed to " + percent(scale) + ":";
    for (std::size_t k = 0; k < why.size(); ++k) reason += (k ? "; " : " ") + why[k];
  } else if (!why.empty()) {
    reason = why.front();
  }
  const Eigen::VectorXd dq = rate * (scale * dt);
  return take(dq, scale, reason, dt, &command);
}

JogResult Jogger::take(const Eigen::VectorXd& dq, double scale, std::string reason, double dt,
                       const Twist* commanded) {
  Impl& m = *impl_;
  const ArmModel& arm = m.world.arm();
  const Eigen::VectorXd q0 = m.robot.currentJoints();
  Eigen::VectorXd q1 = q0 + dq;
  q1 = q1.cwiseMax(arm.lowerLimits()).cwiseMin(arm.upperLimits());
  bool stopped = reason.rfind("stopped", 0) == 0;

  // Stop before contact: samples every kSampleTravel of travel; the first one that comes too
  // close ends the step at the last safe fraction found by bisection.
  const Probe start = m.probe(q0, options_);
  const double floor = std::min(options_.stop_distance, start.clearance) - 1e-6;
  const auto safe = [&](const Probe& p, bool at_end) {
    if (p.self && !start.self) return false;
    if (p.contact && !start.contact) return false;
    if (p.clearance < floor) return false;
    // Starting in contact (a part just taken off the table), the step must leave it.
    if (at_end && start.clearance <= 0.0 && p.clearance <= 0.0) return false;
    return true;
  };
  const std::optional<HeldPart> held_part = m.held();
  double fraction = 1.0;
  Probe last = start;
  if ((q1 - q0).cwiseAbs().maxCoeff() > 0.0) {
    const double travel = m.world.displacementBound(q0, q1, held_part);
    const int n = std::max(1, static_cast<int>(std::ceil(travel / kSampleTravel)));
    double good = 0.0;
    std::optional<double> bad;
    Probe bad_probe;
    for (int i = 1; i <= n; ++i) {
      const double t = static_cast<double>(i) / n;
      const Probe p = m.probe(q0 + t * (q1 - q0), options_);
      if (!safe(p, i == n)) {
        bad = t;
        bad_probe = p;
        break;
      }
      good = t;
      last = p;
    }
    if (bad) {
      double lo = good, hi = *bad;
      for (int k = 0; k < kBisections; ++k) {
        const double mid = 0.5 * (lo + hi);
        const Probe p = m.probe(q0 + mid * (q1 - q0), options_);
        // A bisected end is an end: it must leave a contact it started in.
        if (safe(p, true)) {
          lo = mid;
          last = p;
        } else {
          hi = mid;
          bad_probe = p;
        }
      }
      if (lo > 0.0 && !safe(last, true)) lo = 0.0;
      fraction = lo;
      if (fraction <= 0.0) last = start;
      std::string what;
      if (bad_probe.self) {
        what = bad_probe.self_pair.first + " would touch " + bad_probe.self_pair.second;
      } else if (bad_probe.contact) {
        what = bad_probe.contact_pair.first + " would touch " + bad_probe.contact_pair.second;
      } else {
        what = fixed(last.clearance * 1000.0, 1) + " mm from " + bad_probe.nearest.second + " (" +
               bad_probe.nearest.first + "), stop distance " +
               fixed(options_.stop_distance * 1000.0, 1) + " mm";
        if (fraction <= 0.0 && start.clearance < options_.stop_distance) {
          what = fixed(start.clearance * 1000.0, 1) + " mm from " + start.nearest.second + " (" +
                 start.nearest.first + "): only motion away from it is allowed";
        }
      }
      reason = "stopped: " + what;
      stopped = true;
      q1 = q0 + fraction * (q1 - q0);
    }
  }

  const Pose before = arm.toolPose(q0) * m.point_in_tool;
  if ((q1 - q0).cwiseAbs().maxCoeff() > 0.0) {
    try {
      m.robot.moveJoints({q0, q1}, {0.0, dt});
    } catch (const DriverError& e) {
      throw InputError("", "jog", e.what());
    }
  }
  m.syncParts();

  JogResult r;
  r.q = m.robot.currentJoints();
  r.fraction = fraction;
  r.speed_scale = std::clamp(scale * fraction, 0.0, 1.0);
  r.clearance = last.clearance;
  r.nearest = last.nearest;
  r.tool_pose = arm.toolPose(r.q);
  r.tool_point = r.tool_pose * m.point_in_tool;
  r.held = m.robot.world().held();
  if (commanded != nullptr) {
    r.commanded = *commanded;
    const Eigen::AngleAxisd turn(r.tool_point.linear() * before.linear().transpose());
    r.achieved << (r.tool_point.translation() - before.translation()) / dt,
        turn.axis() * turn.angle() / dt;
    const Twist expected = r.speed_scale * *commanded;
    if (expected.norm() > 1e-12) {
      r.deviation = (r.achieved - expected).norm() / expected.norm();
    }
    r.sigma_min = smallestSingularValue(pointJacobian(arm, q0, m.point_in_tool));
    const double ratio = r.sigma_min / options_.singularity_threshold;
    r.damping = r.sigma_min < options_.singularity_threshold
                    ? options_.max_damping * std::sqrt(1.0 - ratio * ratio)
                    : 0.0;
    if (!stopped && r.deviation > kDeviationWorthSaying) {
      reason += std::string(reason.empty() ? "" : "; ") + "the tool moves " + percent(r.deviation) +
                " off the commanded motion";
    }
  }
  r.reason = std::move(reason);
  if (stopped) {
    r.status = JogResult::Status::Stopped;
  } else if (r.speed_scale < 1.0 - 1e-9) {
    r.status = JogResult::Status::Slowed;
  }
  return r;
}

JogResult Jogger::setGripper(double opening) {
  Impl& m = *impl_;
  const Gripper& gripper = m.world.gripper();
  if (!std::isfinite(opening) || opening < gripper.openingMin() - 1e-9 ||
      opening > gripper.openingMax() + 1e-9) {
    throw InputError("", "opening",
                     fixed(opening * 1000.0, 2) + " mm is outside the gripper's range [" +
                         fixed(gripper.openingMin() * 1000.0, 2) + ", " +
                         fixed(gripper.openingMax() * 1000.0, 2) + "] mm");
  }
  const std::optional<std::string> before = m.robot.world().held();
  try {
    m.robot.setGripper(gripper.clampOpening(opening));
  } catch (const DriverError& e) {
    throw InputError("", "opening", e.what());
  }
  m.syncParts();
  JogResult r = current();
  const std::optional<std::string>& after = m.robot.world().held();
  if (after && !before) {
    r.reason = "gripped " + *after + " at " + fixed(opening * 1000.0, 1) + " mm";
  } else if (before && !after) {
    r.reason = "released " + *before + " where it is";
  }
  return r;
}

JogResult Jogger::openGripper() { return setGripper(impl_->world.gripper().openingMax()); }

JogResult Jogger::closeGripper() {
  Impl& m = *impl_;
  const Gripper& gripper = m.world.gripper();
  const double now = m.robot.currentOpening();
  if (m.robot.world().held()) return setGripper(now);
  // The widest opening at which both fingers touch one part: the fingers meet it there.
  if (m.between(gripper.openingMin()).empty()) {
    JogResult r = setGripper(gripper.openingMin());
    r.reason = "closed on nothing";
    return r;
  }
  double lo = gripper.openingMin(), hi = now;
  if (!m.between(hi).empty()) return setGripper(hi);
  while (hi - lo > 1e-5) {
    const double mid = 0.5 * (lo + hi);
    (m.between(mid).empty() ? hi : lo) = mid;
  }
  return setGripper(lo);
}

}  // namespace handey
