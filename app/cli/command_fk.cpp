// handey-cli fk: where the tool link and every link are at a joint vector.

#include "app/cli/cli_internal.hpp"
#include "core/robot/scene_arm.hpp"
#include "core/world/scene_file.hpp"

namespace handey::cli {

Outcome runFk(const Args& args, std::ostream& err) {
  const Scene scene = loadScene(args.require("scene"));
  const ArmModelPtr arm = loadSceneArm(scene, /*load_meshes=*/false);
  for (const auto& w : arm->warnings()) err << "warning: " << w << "\n";
  const Eigen::VectorXd q =
      args.has("q") ? args.vector("q", arm->dof()) : sceneConfiguration(scene, *arm);
  Json links = Json::object();
  const std::vector<Pose> poses = arm->linkPoses(q);
  for (size_t i = 0; i < poses.size(); ++i) links[arm->links()[i].name] = poseToJson(poses[i]);
  Json limits = Json::array();
  for (const Joint& j : arm->joints()) limits.push_back({j.lower, j.upper});
  if (!arm->withinLimits(q)) err << "warning: --q is outside the joint limits\n";
  return {Json{{"tool_link", arm->toolLink()},
               {"q", toJson(q)},
               {"within_limits", arm->withinLimits(q)},
               {"pose", poseToJson(arm->toolPose(q))},
               {"links", std::move(links)},
               {"joint_limits", std::move(limits)}},
          0};
}

}  // namespace handey::cli
