#include "core/exec/simulated_robot.hpp"

#include <algorithm>
#include <cmath>

#include "core/collision/collision_world.hpp"
#include "core/common/format.hpp"
#include "core/robot/gripper.hpp"
#include "core/robot/scene_arm.hpp"

namespace handey {
namespace {

// How much narrower than the commanded opening both fingers must be inside a part for the
// gripper to hold it (the validator probes the same way).
constexpr double kGripProbe = 0.002;

}  // namespace

SimulatedRobot::SimulatedRobot(Scene world, const SimulatedRobotOptions& options)
    : world_(std::move(world)), options_(options) {
  model_ = Workcell::forScene(world_, options.model);
  collision_ =
      std::make_unique<CollisionWorld>(model_->in(model_->stateOf(world_), model_->collision()));
  q_ = sceneConfiguration(world_, collision_->arm());
  opening_ = collision_->gripper().clampOpening(world_.state.gripper_opening);
  world_.setToolPose(collision_->arm().toolPose(q_));
}

SimulatedRobot::~SimulatedRobot() = default;

std::string SimulatedRobot::name() const { return "simulated " + collision_->arm().name(); }

void SimulatedRobot::moveJoints(const std::vector<Eigen::VectorXd>& path,
                                const std::vector<double>& times) {
  const ArmModel& arm = collision_->arm();
  if (path.empty()) throw DriverError("move-joint: empty path");
  if (times.size() != path.size()) {
    throw DriverError("move-joint: " + std::to_string(times.size()) + " time(s) for " +
                      std::to_string(path.size()) + " waypoints");
  }
  for (size_t k = 0; k < path.size(); ++k) {
    if (path[k].size() != arm.dof() || !path[k].allFinite()) {
      throw DriverError("move-joint: waypoint " + std::to_string(k) + " does not have " +
                        std::to_string(arm.dof()) + " finite joint values");
    }
    if (!arm.withinLimits(path[k], 1e-9)) {
      throw DriverError("move-joint: waypoint " + std::to_string(k) +
                        " is outside the joint limits");
    }
    if (!std::isfinite(times[k]) || (k > 0 && times[k] < times[k - 1])) {
      throw DriverError("move-joint: time " + std::to_string(k) + " is not after the previous");
    }
  }
  const double jump = (path.front() - q_).cwiseAbs().maxCoeff();
  if (jump > options_.continuity_tolerance) {
    throw DriverError("move-joint: the path starts " + fixed(jump, 6) +
                      " rad away from where the arm is");
  }
  q_ = path.back();
  world_.state.q.assign(q_.data(), q_.data() + q_.size());
  world_.setToolPose(arm.toolPose(q_));
  clock_ += times.back() - times.front();
}

void SimulatedRobot::setGripper(double opening) {
  const Gripper& gripper = collision_->gripper();
  if (!std::isfinite(opening) || opening < gripper.openingMin() - 1e-9 ||
      opening > gripper.openingMax() + 1e-9) {
    throw DriverError("gripper: opening " + fixed(opening * 1000.0, 2) +
                      " mm is outside the range [" + fixed(gripper.openingMin() * 1000.0, 2) +
                      ", " + fixed(gripper.openingMax() * 1000.0, 2) + "] mm");
  }
  const double previous = opening_;
  opening_ = gripper.clampOpening(opening);
  world_.state.gripper_opening = opening_;
  if (opening_ > previous && world_.held()) {
    world_.unfix(*world_.held());  // let go: the part stays where it is
    return;
  }
  if (opening_ >= previous || world_.held()) return;
  // Closing: a part both fingers would be inside a little narrower is gripped where it is.
  for (const Body& b : world_.bodies()) {
    if (b.role == BodyRole::Part) collision_->setBodyPose(b.name, b.pose);
  }
  CollisionQuery query;
  query.all_pairs = true;
  query.self = false;
  const CollisionReport r = collision_->check(q_, opening_ - kGripProbe, std::nullopt, query);
  for (const Body& b : world_.bodies()) {
    if (b.role != BodyRole::Part) continue;
    bool left = false, right = false;
    for (const auto& [x, y] : r.pairs) {
      const std::string& finger = x == b.name ? y : (y == b.name ? x : std::string());
      left = left || finger == Gripper::kBoxNames[Gripper::kFingerLeft];
      right = right || finger == Gripper::kBoxNames[Gripper::kFingerRight];
    }
    if (left && right) {
      world_.affix(b.name);
      return;
    }
  }
}

Eigen::VectorXd SimulatedRobot::servoVelocity() const {
  return qdot_.size() == q_.size() ? qdot_ : Eigen::VectorXd::Zero(q_.size());
}

ServoStep SimulatedRobot::servo(const Eigen::VectorXd& target, double dt) {
  const ServoLimits& limits = options_.servo;
  const ArmModel& arm = collision_->arm();
  const int n = arm.dof();
  if (target.size() != n || !target.allFinite()) {
    throw DriverError("servo: the target needs " + std::to_string(n) + " finite joint speeds");
  }
  if (!(dt > 0.0 && dt <= 1.0)) throw DriverError("servo: the period must be in (0, 1] s");
  if (qdot_.size() != n) qdot_ = Eigen::VectorXd::Zero(n);
  if (!solid_) {
    solid_ = std::make_unique<CollisionWorld>(model_->in(model_->stateOf(world_), model_->solid()));
  }
  ServoStep step;
  const double a = limits.max_acceleration;
  Eigen::VectorXd want = target;
  for (int i = 0; i < n; ++i) {
    const double vmax = limits.speed_fraction * arm.joints()[static_cast<size_t>(i)].max_velocity;
    if (std::abs(want[i]) > vmax + 1e-12) {
      want[i] = std::clamp(want[i], -vmax, vmax);
      if (step.limited.empty()) {
        step.limited = "joint " + std::to_string(i + 1) + "'s speed is clamped to its limit of " +
                       fixed(vmax, 3) + " rad/s";
      }
    }
  }
  // The speeds one period on, toward `goal`, within the acceleration limit and braking to
  // stop at the joint limits.
  const auto follow = [&](const Eigen::VectorXd& goal, std::string* why) {
    Eigen::VectorXd v(n);
    for (int i = 0; i < n; ++i) {
      const auto& joint = arm.joints()[static_cast<size_t>(i)];
      double vi = qdot_[i] + std::clamp(goal[i] - qdot_[i], -a * dt, a * dt);
      // The fastest speed that still stops before the limit ahead, from where this step ends.
      const double room = vi > 0 ? joint.upper - q_[i] : q_[i] - joint.lower;
      const double stoppable = std::sqrt(2.0 * a * std::max(0.0, room - std::abs(vi) * dt));
      if (std::abs(vi) > stoppable) {
        // Braking as hard as allowed if even that is not enough (the clamp below ends it).
        const double braked = vi * qdot_[i] > 0 ? std::max(0.0, std::abs(qdot_[i]) - a * dt) : 0.0;
        vi = std::copysign(std::min(std::abs(vi), std::max(stoppable, braked)), vi);
        if (why != nullptr && why->empty()) {
          *why = "joint " + std::to_string(i + 1) + " brakes before its limit";
        }
      }
      v[i] = vi;
    }
    return v;
  };
  const auto next = [&](const Eigen::VectorXd& v) {
    Eigen::VectorXd q = q_ + v * dt;
    for (int i = 0; i < n; ++i) {
      const auto& joint = arm.joints()[static_cast<size_t>(i)];
      q[i] = std::clamp(q[i], joint.lower, joint.upper);
    }
    return q;
  };
  std::optional<HeldPart> held;
  if (world_.held()) {
    held = HeldPart{*world_.held(), arm.toolPose(q_).inverse() * world_.body(*world_.held()).pose};
  }
  CollisionQuery query;
  query.want_clearance = true;
  query.clearance_limit = limits.contact_margin;
  const auto contactAt = [&](const Eigen::VectorXd& q) {
    const CollisionReport r = solid_->check(q, opening_, held, query);
    return r.collision || r.clearance < limits.contact_margin
               ? std::optional<std::pair<std::string, std::string>>(
                     r.collision && !r.pairs.empty() ? r.pairs.front() : r.closest_pair)
               : std::nullopt;
  };
  Eigen::VectorXd v = follow(want, &step.limited);
  // Where the arm would stop from there: if that is in contact, brake now.
  Eigen::VectorXd stop = next(v);
  for (int i = 0; i < n; ++i) stop[i] += std::copysign(v[i] * v[i] / (2.0 * a), v[i]);
  if (v.cwiseAbs().maxCoeff() > 1e-12) {
    if (const auto pair = contactAt(stop)) {
      v = follow(Eigen::VectorXd::Zero(n), nullptr);
      step.contact_stop = true;
      step.limited = "braking before contact: " + pair->first + " / " + pair->second + " ahead";
      if (const auto now = contactAt(next(v))) {
        v.setZero();  // even braking would touch: held where it is
        step.limited = "stopped before contact: " + now->first + " / " + now->second;
      }
    }
  }
  const Eigen::VectorXd q = next(v);
  qdot_ = v;
  for (int i = 0; i < n; ++i) {
    if (q[i] == arm.joints()[static_cast<size_t>(i)].lower ||
        q[i] == arm.joints()[static_cast<size_t>(i)].upper) {
      qdot_[i] = 0.0;
    }
  }
  if ((q - q_).cwiseAbs().maxCoeff() > 0.0) moveJoints({q_, q}, {0.0, dt});
  step.velocity = qdot_;
  return step;
}

DepthMap SimulatedRobot::acquireDepth() {
  RangeSimOptions options = options_.range;
  options.seed = options_.range.seed + static_cast<uint64_t>(depth_maps_);
  ++depth_maps_;
  return renderDepth(world_, CameraModel::fromRangeFinder(world_.range_finder), options);
}

}  // namespace handey
