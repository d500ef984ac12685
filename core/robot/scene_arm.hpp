#pragma once
// The arm a scene names: its URDF read with the scene's packages, base pose, tool link and
// SRDF, and the scene's current joint vector checked against it.

#include <Eigen/Core>

#include "core/robot/arm_model.hpp"
#include "core/world/scene.hpp"

namespace handey {

UrdfOptions urdfOptionsFromScene(const Scene& scene);

/// Loads the scene's robot. Throws InputError naming the scene and "robot.urdf" when the
/// scene names none, and the URDF's own errors otherwise. `load_meshes` false reads the
/// kinematics only (fast, for fk/ik).
ArmModelPtr loadSceneArm(const Scene& scene, bool load_meshes = true);

/// The scene's current configuration (state.q, else home), checked against the arm: its
/// length must match and it must lie inside the joint limits (InputError naming the field).
Eigen::VectorXd sceneConfiguration(const Scene& scene, const ArmModel& arm);

}  // namespace handey
