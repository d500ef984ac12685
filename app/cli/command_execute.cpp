// handey-cli execute: runs an approved plan on the simulated robot and writes the world it
// leaves. Without an approval nothing moves (exit 1); a stale plan, or a plan file edited since
// the approval (--approved-digest), is refused the same way.

#include <cstdlib>
#include <memory>
#include <tuple>

#include "app/cli/cli_internal.hpp"
#include "core/common/digest.hpp"
#include "core/common/error.hpp"
#include "core/exec/execute.hpp"
#include "core/exec/network_robot.hpp"
#include "core/exec/robot_link.hpp"
#include "core/exec/simulated_robot.hpp"
#include "core/task/partial.hpp"
#include "core/task/plan.hpp"
#include "core/task/plan_validator.hpp"
#include "core/task/task.hpp"
#include "core/world/scene_file.hpp"

namespace handey::cli {

NetworkRobotOptions linkOptions(const Args& args) {
  NetworkRobotOptions link;
  std::tie(link.host, link.port) = parseRobotAddress(args.require("robot"));
  if (const auto file = args.get("token-file")) {
    link.token = readLinkToken(*file);
  } else if (const char* env = std::getenv("HANDEY_ROBOT_TOKEN")) {
    link.token = env;
  } else {
    throw InputError("", "--token-file",
                     "the robot link needs the shared token (--token-file or "
                     "$HANDEY_ROBOT_TOKEN)");
  }
  link.motion_time_scale = args.number("time-scale", 1.0);
  link.allow_remote = args.flag("allow-remote");
  return link;
}

Outcome runExecute(const Args& args, std::ostream& err) {
  const ScenePlan loaded = loadScenePlan(args);
  const Scene& scene = loaded.scene;
  // One workcell model for the validation and the simulated robot, built when first needed.
  WorkcellPtr model;
  const auto modelOf = [&] {
    if (!model) model = Workcell::build(scene);
    return model;
  };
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
  // --approve: the operator approves the plan file as it is read now; --approved-digest: the
  // approval given earlier to the plan validate showed, which an edited file no longer matches.
  const auto approved_digest = args.get("approved-digest");
  if (approved_digest && args.flag("approve")) {
    throw InputError("", "--approved-digest", "give either --approve or --approved-digest");
  }
  if (!approved_digest && !args.flag("approve")) {
    return refused(
        "not approved: review the plan (handey-cli validate) and pass --approve or "
        "--approved-digest");
  }
  const Approval approval = approved_digest ? Approval{*approved_digest} : approve(plan);
  if (approval.plan_digest.empty()) {
    throw InputError("", "--approved-digest", "is empty");
  }
  if (Digest::isLegacyDigest(approval.plan_digest)) return refused(legacyApprovalText());
  if (approved_digest && !Digest::looksLikeDigest(*approved_digest)) {
    throw InputError("", "--approved-digest",
                     "expected the plan_digest validate printed (64 hexadecimal digits), got '" +
                         approved_digest->substr(0, 80) + "'");
  }
  if (approval.plan_digest != planDigest(plan)) {
    return refused("approved for another plan: the approval is bound to plan " +
                   approval.plan_digest.substr(0, 12) + ", " + plan_path + " is now plan " +
                   planDigest(plan).substr(0, 12) + " (edited since it was approved?)");
  }
  // A portion of a task (handey-cli partial: no task file, no task steps) is checked as one;
  // a task's plan holds for the task as it was planned: an edited task file withdraws it.
  const bool portion = plan.task.empty() && plan.task_steps.empty();
  if (portion) {
    if (plan.scene_fingerprint == sceneFingerprint(scene)) {
      const ValidationReport checked = validatePartialPlan(scene, plan, nullptr, {}, modelOf());
      if (!checked.ok)
        return refused("the plan does not pass validation: " + checked.problems.front());
    }
  } else {
    const Task task = loadTask(planTaskPath(plan, plan_path));
    if (!plan.task_fingerprint.empty() && plan.task_fingerprint != taskFingerprint(task)) {
      return refused("the task " + planTaskPath(plan, plan_path) +
                     " was edited since the plan was made (task fingerprint " +
                     plan.task_fingerprint.substr(0, 12) + ", the file now " +
                     taskFingerprint(task).substr(0, 12) +
                     "): plan it again and approve that plan");
    }
    // Only a plan that passes validation in this world runs (a stale one is refused below).
    if (plan.scene_fingerprint == sceneFingerprint(scene)) {
      const ValidationReport checked = validatePlan(modelOf(), task, plan);
      if (!checked.ok)
        return refused("the plan does not pass validation: " + checked.problems.front());
    }
  }
  Scene world = scene;
  // --robot HOST:PORT: a controller over the robot link (handey-robotd or a cell's bridge),
  // else the simulated robot in this process.
  std::unique_ptr<RobotDriver> robot_owner;
  if (args.has("robot")) {
    const NetworkRobotOptions link = linkOptions(args);
    try {
      robot_owner = std::make_unique<NetworkRobot>(link);
    } catch (const DriverError& e) {
      return refused(e.what());
    }
  } else {
    SimulatedRobotOptions simulated;
    simulated.model = modelOf();
    robot_owner = std::make_unique<SimulatedRobot>(scene, simulated);
  }
  RobotDriver& robot = *robot_owner;
  ExecuteOptions options;
  if (model) options.arm = model->armPtr();
  options.progress = [&err](int index, int count, const PlanOp& op) {
    err << "  op " << index + 1 << "/" << count << " " << toString(op.kind)
        << (op.purpose.empty() ? "" : " (" + op.purpose + ")") << "\n";
  };
  const ExecutionReport report = execute(plan, approval, world, robot, options);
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
  // A link lost mid-plan: the last joints the controller reported are not known to be where
  // the arm is, and the scene written says so.
  if (!robot.stateKnown()) world.state.known = false;
  out["state_known"] = world.state.known;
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
