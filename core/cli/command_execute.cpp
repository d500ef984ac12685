// handey-cli execute: runs an approved plan on the simulated robot and writes the world it
// leaves. Without --approve nothing moves (exit 1); a stale plan is refused the same way.

#include <cstdlib>
#include <fstream>
#include <memory>

#include "core/cli/cli_internal.hpp"
#include "core/common/error.hpp"
#include "core/exec/execute.hpp"
#include "core/exec/network_robot.hpp"
#include "core/exec/simulated_robot.hpp"
#include "core/task/plan.hpp"
#include "core/task/plan_validator.hpp"
#include "core/task/task.hpp"
#include "core/world/scene_file.hpp"

namespace handey::cli {

Outcome runExecute(const Args& args, std::ostream& err) {
  const ScenePlan loaded = loadScenePlan(args);
  const Scene& scene = loaded.scene;
  const Plan& plan = loaded.plan;
  const std::string& plan_path = loaded.plan_path;
  const auto refused = [&](const std::string& reason) {
    err << "handey-cli execute: refused: " << reason << "\n";
    return Outcome{Json{{"status", "refused"},
                        {"reason", reason},
                        {"ops_executed", 0},
                        {"ops", plan.ops.size()}},
                   1};
  };
  if (!args.flag("approve")) {
    return refused("not approved: review the plan (handey-cli validate) and pass --approve");
  }
  // Only a plan that passes validation in this world runs (a stale one is refused below).
  if (plan.scene_fingerprint == sceneFingerprint(scene)) {
    const ValidationReport checked =
        validatePlan(scene, loadTask(planTaskPath(plan, plan_path)), plan);
    if (!checked.ok)
      return refused("the plan does not pass validation: " + checked.problems.front());
  }
  Scene world = scene;
  // --robot HOST:PORT: a controller over the robot link (handey-robotd or a cell's bridge),
  // else the simulated robot in this process.
  std::unique_ptr<RobotDriver> robot_owner;
  if (const auto address = args.get("robot")) {
    NetworkRobotOptions link;
    const auto colon = address->rfind(':');
    if (colon == std::string::npos || colon == 0) {
      throw InputError("", "--robot", "'" + *address + "' is not HOST:PORT");
    }
    link.host = address->substr(0, colon);
    try {
      std::size_t used = 0;
      link.port = std::stoi(address->substr(colon + 1), &used);
      if (used != address->size() - colon - 1) throw std::invalid_argument("trailing");
    } catch (const std::exception&) {
      throw InputError("", "--robot", "'" + *address + "' has no valid port");
    }
    if (const auto file = args.get("token-file")) {
      std::ifstream in(*file);
      if (!in || !std::getline(in, link.token) || link.token.empty()) {
        throw InputError(*file, "--token-file", "cannot be read or is empty");
      }
    } else if (const char* env = std::getenv("HANDEY_ROBOT_TOKEN")) {
      link.token = env;
    } else {
      throw InputError("", "--token-file",
                       "the robot link needs the shared token (--token-file or "
                       "$HANDEY_ROBOT_TOKEN)");
    }
    link.motion_time_scale = args.number("time-scale", 1.0);
    link.allow_remote = args.flag("allow-remote");
    try {
      robot_owner = std::make_unique<NetworkRobot>(link);
    } catch (const DriverError& e) {
      return refused(e.what());
    }
  } else {
    robot_owner = std::make_unique<SimulatedRobot>(scene);
  }
  RobotDriver& robot = *robot_owner;
  ExecuteOptions options;
  options.progress = [&err](int index, int count, const PlanOp& op) {
    err << "  op " << index + 1 << "/" << count << " " << toString(op.kind)
        << (op.purpose.empty() ? "" : " (" + op.purpose + ")") << "\n";
  };
  const ExecutionReport report = execute(plan, approve(plan), world, robot, options);
  if (report.status == ExecutionReport::Status::Refused) return refused(report.reason);

  Json parts = Json::object();
  for (const std::string& name : report.parts_moved)
    parts[name] = poseToJson(world.body(name).pose);
  Json out = {{"status", toString(report.status)},
              {"reason", report.reason},
              {"ops_executed", report.ops_executed},
              {"ops", plan.ops.size()},
              {"parts", parts},
              {"held", world.held() ? Json(*world.held()) : Json(nullptr)},
              {"time_s", report.time_s},
              {"depth_maps", report.depth_maps},
              {"driver", report.driver}};
  // The world has changed once anything ran, also when an operation failed half-way.
  if (auto file = args.get("out"); file && report.ops_executed > 0) {
    saveScene(world, *file);
    out["scene_out"] = *file;
  }
  const bool completed = report.status == ExecutionReport::Status::Completed;
  err << "handey-cli execute: " << toString(report.status) << ", " << report.ops_executed << " of "
      << plan.ops.size() << " operations";
  if (!completed) err << ": " << report.reason;
  err << "\n";
  return {out, completed ? 0 : 1};
}

}  // namespace handey::cli
