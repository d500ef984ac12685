#include "core/robot/scene_arm.hpp"

#include "core/common/error.hpp"

namespace handey {

UrdfOptions urdfOptionsFromScene(const Scene& scene) {
  UrdfOptions options;
  options.packages = scene.robot.packages;
  options.base_pose = scene.robot.base_pose;
  options.tool_link = scene.robot.tool_link;
  options.srdf = scene.robot.srdf_resolved;
  return options;
}

ArmModelPtr loadSceneArm(const Scene& scene, bool load_meshes) {
  HANDEY_THROW_UNLESS(!scene.robot.urdf_resolved.empty(), scene.source, "robot.urdf",
                      "the scene names no robot");
  UrdfOptions options = urdfOptionsFromScene(scene);
  options.load_meshes = load_meshes;
  return ArmModel::loadUrdf(scene.robot.urdf_resolved, options);
}

Eigen::VectorXd sceneConfiguration(const Scene& scene, const ArmModel& arm) {
  const bool from_state = !scene.state.q.empty();
  const std::vector<double>& values = from_state ? scene.state.q : scene.robot.home;
  const std::string field = from_state ? "state.q" : "robot.home";
  HANDEY_THROW_UNLESS(static_cast<int>(values.size()) == arm.dof(), scene.source, field,
                      "has " + std::to_string(values.size()) + " values, the arm has " +
                          std::to_string(arm.dof()) + " joints");
  const Eigen::VectorXd q = Eigen::Map<const Eigen::VectorXd>(values.data(), arm.dof());
  for (int i = 0; i < arm.dof(); ++i) {
    const Joint& j = arm.joints()[i];
    HANDEY_THROW_UNLESS(q(i) >= j.lower - 1e-9 && q(i) <= j.upper + 1e-9, scene.source,
                        field + "[" + std::to_string(i) + "]",
                        std::to_string(q(i)) + " is outside the limits of joint " + j.name + " [" +
                            std::to_string(j.lower) + ", " + std::to_string(j.upper) + "]");
  }
  return q;
}

}  // namespace handey
