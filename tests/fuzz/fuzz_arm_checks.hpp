#pragma once
// What every arm model that loads must satisfy, for the URDF and SRDF fuzz targets: finite
// kinematics and geometry, and forward kinematics that can be evaluated without throwing.

#include <Eigen/Core>
#include <string>

#include "core/robot/arm_model.hpp"
#include "tests/fuzz/fuzz_support.hpp"

namespace handey::fuzz {

inline void checkArm(const ArmModel& arm) {
  for (const Joint& j : arm.joints()) {
    if (!j.origin.matrix().allFinite() || !j.axis.allFinite() || !std::isfinite(j.lower) ||
        !std::isfinite(j.upper) || !(j.lower <= j.upper) || !(j.max_velocity > 0.0)) {
      fail("ArmModel::loadUrdf", "accepted joint '" + j.name +
                                     "' with a non-finite origin, axis "
                                     "or limits");
    }
  }
  for (const Link& l : arm.links()) {
    for (const auto* list : {&l.visual, &l.collision}) {
      for (const LinkGeometry& g : *list) {
        if (!g.origin.matrix().allFinite()) {
          fail("ArmModel::loadUrdf", "accepted link '" + l.name + "' with a non-finite origin");
        }
      }
    }
  }
  if (static_cast<int>(arm.links().size()) != arm.dof() + 1) {
    fail("ArmModel::loadUrdf", "links() is not one more than the joints");
  }
  for (const auto& [a, b] : arm.disabledPairs()) {
    if (arm.linkIndex(a) < 0 || arm.linkIndex(b) < 0) {
      fail("ArmModel::loadUrdf", "a disabled pair names a link the model does not have");
    }
  }
  mustSucceed("ArmModel forward kinematics", [&] {
    const Eigen::VectorXd q = 0.5 * (arm.lowerLimits() + arm.upperLimits());
    arm.linkPoses(q);
    arm.toolPose(q);
    arm.jacobian(q);
  });
}

}  // namespace handey::fuzz
