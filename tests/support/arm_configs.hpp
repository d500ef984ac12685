#pragma once
// Arm configurations the collision tests share: the scene's home, the bundled workcell's
// grasp of part A, and seeded random configurations inside the joint limits.

#include <Eigen/Core>
#include <random>

#include "core/robot/arm_model.hpp"
#include "core/world/scene.hpp"

namespace handey::test {

inline Eigen::VectorXd homeOf(const Scene& scene) {
  return Eigen::Map<const Eigen::VectorXd>(scene.robot.home.data(),
                                           static_cast<Eigen::Index>(scene.robot.home.size()));
}

/// The configuration of models/README.md where the gripper, pointing down, straddles part A.
inline Eigen::VectorXd graspA() {
  Eigen::VectorXd q(6);
  q << 0.230, 0.227, -3.116, 0.000, -0.253, -0.270;
  return q;
}

inline Eigen::VectorXd randomWithinLimits(const ArmModel& arm, std::mt19937& rng) {
  Eigen::VectorXd q(arm.dof());
  for (int i = 0; i < arm.dof(); ++i) {
    std::uniform_real_distribution<double> u(arm.joints()[i].lower, arm.joints()[i].upper);
    q[i] = u(rng);
  }
  return q;
}

}  // namespace handey::test
