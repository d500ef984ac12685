#pragma once
// Rigid poses and the conversions of the file formats (URDF roll-pitch-yaw convention:
// fixed axes, R = Rz(yaw) * Ry(pitch) * Rx(roll)).

#include <Eigen/Geometry>

namespace handey {

using Pose = Eigen::Isometry3d;

/// Pose from translation and roll-pitch-yaw (radians).
Pose poseFromXyzRpy(const Eigen::Vector3d& xyz, const Eigen::Vector3d& rpy);

/// Pose from translation and a quaternion given as (x, y, z, w); the quaternion is normalised.
Pose poseFromXyzQuat(const Eigen::Vector3d& xyz, const Eigen::Vector4d& quat_xyzw);

/// Roll-pitch-yaw of a rotation, with pitch in [-pi/2, pi/2] and roll, yaw in (-pi, pi].
Eigen::Vector3d rpyFromRotation(const Eigen::Matrix3d& rotation);

/// Angle of the rotation between two poses' orientations (radians, in [0, pi]).
double rotationDistance(const Pose& a, const Pose& b);

/// True when every entry of the pose's matrix is finite.
bool isFinite(const Pose& pose);

}  // namespace handey
