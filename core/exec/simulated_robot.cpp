#include "core/exec/simulated_robot.hpp"

#include <cmath>
#include <cstdio>

#include "core/collision/collision_world.hpp"
#include "core/robot/gripper.hpp"
#include "core/robot/scene_arm.hpp"

namespace handey {
namespace {

// How much narrower than the commanded opening both fingers must be inside a part for the
// gripper to hold it (the validator probes the same way).
constexpr double kGripProbe = 0.002;

std::string num(double v, int digits = 4) {
  char text[64];
  std::snprintf(text, sizeof(text), "%.*f", digits, v);
  return text;
}

}  // namespace

SimulatedRobot::SimulatedRobot(Scene world, const SimulatedRobotOptions& options)
    : world_(std::move(world)), options_(options) {
  collision_ = std::make_unique<CollisionWorld>(makeCollisionWorld(world_));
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
    throw DriverError("move-joint: the path starts " + num(jump, 6) +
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
    throw DriverError("gripper: opening " + num(opening * 1000.0, 2) +
                      " mm is outside the range [" + num(gripper.openingMin() * 1000.0, 2) + ", " +
                      num(gripper.openingMax() * 1000.0, 2) + "] mm");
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

DepthMap SimulatedRobot::acquireDepth() {
  RangeSimOptions options = options_.range;
  options.seed = options_.range.seed + static_cast<uint64_t>(depth_maps_);
  ++depth_maps_;
  return renderDepth(world_, CameraModel::fromRangeFinder(world_.range_finder), options);
}

}  // namespace handey
