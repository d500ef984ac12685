// handey-cli collide: does the arm, with the gripper at an opening and maybe a held part,
// touch anything the planner knows of at a configuration; how close is it.

#include <cmath>

#include "app/cli/cli_internal.hpp"
#include "core/collision/collision_world.hpp"
#include "core/common/error.hpp"
#include "core/robot/scene_arm.hpp"
#include "core/world/scene_file.hpp"

namespace handey::cli {

namespace {
Json pairJson(const std::pair<std::string, std::string>& p) {
  if (p.first.empty() && p.second.empty()) return nullptr;
  return Json::array({p.first, p.second});
}
}  // namespace

Outcome runCollide(const Args& args, std::ostream& err) {
  const Scene scene = loadScene(args.require("scene"));
  const CollisionWorld world = makeCollisionWorld(scene);
  for (const auto& w : world.arm().warnings()) err << "warning: " << w << "\n";
  for (const auto& w : world.warnings()) err << "warning: " << w << "\n";
  const ArmModel& arm = world.arm();
  const Eigen::VectorXd q =
      args.has("q") ? args.vector("q", arm.dof()) : sceneConfiguration(scene, arm);
  const double opening =
      args.has("gripper")
          ? world.gripper().validatedOpening(args.number("gripper", 0.0), "--gripper")
          : world.gripper().clampOpening(scene.state.gripper_opening);
  const std::optional<HeldPart> held = heldPart(args, scene, arm, q);
  CollisionQuery query;
  query.all_pairs = true;
  query.want_clearance = true;
  const CollisionReport report = world.check(q, opening, held, query);
  Json pairs = Json::array();
  for (const auto& p : report.pairs) pairs.push_back(pairJson(p));
  err << "handey-cli collide: " << (report.collision ? "collision" : "free");
  if (report.collision) err << " (" << report.pairs.size() << " pair(s))";
  err << "\n";
  return {
      Json{{"collision", report.collision},
           {"pairs", std::move(pairs)},
           {"clearance", std::isfinite(report.clearance) ? Json(report.clearance) : Json(nullptr)},
           {"closest_pair", pairJson(report.closest_pair)},
           {"q", toJson(q)},
           {"opening", opening},
           {"held", held ? Json(held->name) : Json(nullptr)}},
      0};
}

}  // namespace handey::cli
