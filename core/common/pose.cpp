#include "core/common/pose.hpp"

#include <algorithm>
#include <cmath>

namespace handey {

Pose poseFromXyzRpy(const Eigen::Vector3d& xyz, const Eigen::Vector3d& rpy) {
  Pose pose = Pose::Identity();
  pose.linear() = (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
                   Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
                   Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
                      .toRotationMatrix();
  pose.translation() = xyz;
  return pose;
}

Pose poseFromXyzQuat(const Eigen::Vector3d& xyz, const Eigen::Vector4d& quat_xyzw) {
  Eigen::Quaterniond q(quat_xyzw.w(), quat_xyzw.x(), quat_xyzw.y(), quat_xyzw.z());
  q.normalize();
  Pose pose = Pose::Identity();
  pose.linear() = q.toRotationMatrix();
  pose.translation() = xyz;
  return pose;
}

Eigen::Vector3d rpyFromRotation(const Eigen::Matrix3d& r) {
  // R = Rz(y) Ry(p) Rx(r): r20 = -sin(p).
  const double sp = std::clamp(-r(2, 0), -1.0, 1.0);
  const double pitch = std::asin(sp);
  double roll, yaw;
  if (std::abs(sp) < 1.0 - 1e-12) {
    roll = std::atan2(r(2, 1), r(2, 2));
    yaw = std::atan2(r(1, 0), r(0, 0));
  } else {
    // Gimbal lock: only roll - yaw (or roll + yaw) is defined; put it all in yaw.
    roll = 0.0;
    yaw = std::atan2(-r(0, 1), r(1, 1));
  }
  return {roll, pitch, yaw};
}

double rotationDistance(const Pose& a, const Pose& b) {
  const Eigen::Matrix3d rel = a.linear().transpose() * b.linear();
  return Eigen::AngleAxisd(rel).angle();
}

bool isFinite(const Pose& pose) { return pose.matrix().allFinite(); }

}  // namespace handey
