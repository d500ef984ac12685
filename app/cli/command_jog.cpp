// handey-cli jog and partial: the teleoperation panel's logic from the command line. `jog` runs
// one jog command for a duration in control steps and prints the trajectory with the reasons;
// `partial` plans a portion of a task from the arm's current state and prints (or saves) the
// plan.

#include <chrono>
#include <cmath>
#include <set>
#include <thread>

#include "app/cli/cli_internal.hpp"
#include "core/common/error.hpp"
#include "core/exec/jog.hpp"
#include "core/exec/network_robot.hpp"
#include "core/exec/robot_jog.hpp"
#include "core/perception/occupancy.hpp"
#include "core/robot/gripper.hpp"
#include "core/robot/scene_arm.hpp"
#include "core/task/partial.hpp"
#include "core/task/task.hpp"
#include "core/world/scene_file.hpp"

namespace handey::cli {
namespace {

// The scene with the arm at --q, the gripper at --gripper and --held affixed where it is.
Scene sceneAtState(const Args& args) {
  Scene scene = loadScene(args.require("scene"));
  const ArmModelPtr arm = loadSceneArm(scene, /*load_meshes=*/false);
  // Only what the arguments change: a plan is bound to the world's fingerprint, and the scene
  // file as it is must give the same one.
  Eigen::VectorXd q = sceneConfiguration(scene, *arm);
  if (args.has("q")) {
    q = args.vector("q", arm->dof());
    if (!arm->withinLimits(q, 1e-9)) throw InputError("", "--q", "is outside the joint limits");
    scene.state.q.assign(q.data(), q.data() + q.size());
    scene.setToolPose(arm->toolPose(q));  // a held part follows the tool
  }
  if (args.has("gripper")) {
    scene.state.gripper_opening =
        Gripper(scene.gripper).validatedOpening(args.number("gripper", 0.0), "--gripper");
  }
  if (args.has("held")) {
    const std::optional<HeldPart> held = heldPart(args, scene, *arm, q);
    if (scene.held()) scene.unfix(*scene.held());
    scene.setToolPose(arm->toolPose(q));
    scene.affix(held->name);
  }
  return scene;
}

Json jogStep(double t, const JogResult& r) {
  Json j{{"time", std::round(t * 1e6) / 1e6},
         {"q", toJson(r.q)},
         {"status", toString(r.status)},
         {"speed_scale", r.speed_scale},
         {"reason", r.reason},
         {"clearance", r.clearance},
         {"nearest", r.nearest.first.empty() ? Json(nullptr)
                                             : Json::array({r.nearest.first, r.nearest.second})},
         {"tool_pose", poseToJson(r.tool_pose)},
         {"tool_point", poseToJson(r.tool_point)},
         {"held", r.held ? Json(*r.held) : Json(nullptr)}};
  if (r.commanded.norm() > 0) {
    j["commanded"] = toJson(Eigen::VectorXd(r.commanded));
    j["achieved"] = toJson(Eigen::VectorXd(r.achieved));
    j["deviation"] = r.deviation;
    j["sigma_min"] = r.sigma_min;
    j["damping"] = r.damping;
  }
  return j;
}

// jog --robot: the same jog streamed to a controller in real time, a period every dt; then a
// stop, and the controller's state until its arm stands still.
Outcome jogRobot(const Args& args, std::ostream& err, const Scene& scene, const JogOptions& options,
                 bool joint_mode, const std::string& joint, double speed, const JogTwist& twist,
                 double dt, double duration) {
  if (dt > 0.05) {
    throw InputError("", "--dt", "streamed to a controller, a period is at most 0.05 s (20 Hz)");
  }
  std::unique_ptr<NetworkRobot> robot;
  try {
    robot = std::make_unique<NetworkRobot>(linkOptions(args));
  } catch (const DriverError& e) {
    return Outcome{Json{{"status", "refused"}, {"reason", e.what()}}, 1};
  }
  Json steps = Json::array();
  std::vector<std::string> reasons;
  std::string failure;
  const auto t0 = std::chrono::steady_clock::now();
  const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(dt));
  const int n = static_cast<int>(std::ceil(duration / dt - 1e-9));
  try {
    RobotJogStream stream(scene, *robot, options);
    for (int k = 1; k <= n; ++k) {
      const RobotJogTick tick =
          joint_mode ? stream.jogJoint(joint, speed, dt) : stream.jogCartesian(twist, dt);
      Json j = jogStep(k * dt, tick.look_ahead);
      j["sent_qdot"] = toJson(tick.sent_qdot);
      j["reported_q"] = toJson(tick.reported_q);
      if (tick.reported_qdot.size() > 0) j["reported_qdot"] = toJson(tick.reported_qdot);
      j["controller_note"] = tick.controller_note;
      steps.push_back(std::move(j));
      for (const std::string& why : {tick.look_ahead.reason, tick.controller_note}) {
        if (!why.empty() && std::find(reasons.begin(), reasons.end(), why) == reasons.end()) {
          reasons.push_back(why);
        }
      }
      std::this_thread::sleep_until(t0 + k * period);
    }
    stream.stop();
  } catch (const DriverError& e) {
    failure = e.what();
  }
  // The controller's arm until it stands still (it stops by itself on a lost link).
  double stopped_after = -1.0;
  const auto t_stop = std::chrono::steady_clock::now();
  if (failure.empty()) {
    try {
      while (std::chrono::steady_clock::now() - t_stop < std::chrono::seconds(2)) {
        robot->refreshState();
        if (robot->reportedVelocity().size() == 0 ||
            robot->reportedVelocity().cwiseAbs().maxCoeff() == 0.0) {
          stopped_after =
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t_stop).count();
          break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
      }
    } catch (const DriverError& e) {
      failure = e.what();
    }
  }
  Json out{{"status", failure.empty() ? "completed" : "failed"},
           {"reason", failure},
           {"driver", robot->name()},
           {"steps", steps},
           {"reasons", reasons},
           {"dt", dt},
           {"stop_distance", options.stop_distance},
           {"final_reported_q", toJson(robot->currentJoints())},
           {"state_known", robot->stateKnown()},
           {"stopped_after_s", stopped_after < 0 ? Json(nullptr) : Json(stopped_after)}};
  err << "handey-cli jog: " << steps.size() << " period(s) streamed to " << robot->name()
      << (failure.empty() ? "" : ", failed: " + failure) << "\n";
  return Outcome{out, failure.empty() ? 0 : 1};
}

}  // namespace

Outcome runJog(const Args& args, std::ostream& err) {
  const Scene scene = sceneAtState(args);
  JogOptions options;
  options.stop_distance = args.number("stop-distance", options.stop_distance);
  if (auto near = args.get("approach")) options.approach_bodies.push_back(*near);
  Jogger jogger(scene, options);
  const double dt = args.number("dt", 0.04);
  const double duration = args.number("duration", 1.0);
  if (!(dt > 0) || !std::isfinite(dt)) throw InputError("", "--dt", "must be positive seconds");
  if (!(duration > 0) || !std::isfinite(duration) || duration / dt > 100000) {
    throw InputError("", "--duration", "must be positive seconds, at most 100000 steps of --dt");
  }
  const bool joint_mode = args.has("joint");
  if (joint_mode == args.has("twist")) {
    throw InputError("", "--joint / --twist", "give exactly one of --joint N --speed f or --twist");
  }
  std::string joint;
  double speed = 0.0;
  JogTwist twist;
  if (joint_mode) {
    joint = args.require("joint");
    if (!joint.empty() && joint.find_first_not_of("0123456789") == std::string::npos)
      joint = "joint " + joint;
    speed = args.number("speed", 0.5);
  } else {
    const Eigen::VectorXd v = args.vector("twist", 6);
    twist.linear = v.head<3>();
    twist.angular = v.tail<3>();
    const std::string frame = args.get("frame").value_or("tool");
    const std::optional<JogFrame> f = jogFrameFromString(frame);
    if (!f) throw InputError("", "--frame", "must be tool or world, not '" + frame + "'");
    twist.frame = *f;
  }
  if (args.has("robot")) {
    return jogRobot(args, err, scene, options, joint_mode, joint, speed, twist, dt, duration);
  }
  Json steps = Json::array();
  std::vector<std::string> reasons;
  const JogResult start = jogger.current();
  steps.push_back(jogStep(0.0, start));
  const int n = static_cast<int>(std::ceil(duration / dt - 1e-9));
  JogResult last = start;
  int stopped_at = -1;
  for (int k = 1; k <= n; ++k) {
    last = joint_mode ? jogger.jogJoint(joint, speed, dt) : jogger.jogCartesian(twist, dt);
    steps.push_back(jogStep(k * dt, last));
    if (!last.reason.empty() &&
        std::find(reasons.begin(), reasons.end(), last.reason) == reasons.end()) {
      reasons.push_back(last.reason);
    }
    // Stopped and no longer moving: the rest of the command would repeat it.
    if (last.status == JogResult::Status::Stopped && last.fraction <= 0.0) {
      stopped_at = k;
      break;
    }
  }
  Json out{
      {"steps", steps},
      {"final", jogStep(steps.size() > 1 ? (stopped_at > 0 ? stopped_at : n) * dt : 0.0, last)},
      {"reasons", reasons},
      {"dt", dt},
      {"stop_distance", options.stop_distance}};
  err << "handey-cli jog: " << steps.size() - 1 << " step(s), final status "
      << toString(last.status) << (last.reason.empty() ? "" : " (" + last.reason + ")")
      << ", clearance " << last.clearance * 1000.0 << " mm\n";
  return Outcome{out, 0};
}

Outcome runPartial(const Args& args, std::ostream& err) {
  Scene scene = sceneAtState(args);
  // --robot: from where the connected controller reports the arm (after a jog), so that the
  // plan starts there and the controller accepts it.
  std::string driver;
  if (args.has("robot")) {
    if (args.has("q") || args.has("gripper")) {
      throw InputError("", "--robot", "the state comes from the controller: no --q or --gripper");
    }
    try {
      NetworkRobot robot(linkOptions(args));
      robot.refreshState();
      const ArmModelPtr arm = loadSceneArm(scene, /*load_meshes=*/false);
      const Eigen::VectorXd q = robot.currentJoints();
      if (q.size() != arm->dof() || !arm->withinLimits(q, 1e-9)) {
        throw InputError("", "--robot",
                         "the controller reports joints this scene's arm cannot have");
      }
      if (robot.holding().value_or(false) && !scene.held()) {
        throw InputError("", "--held",
                         "the controller's gripper holds a part: name it with --held NAME");
      }
      scene.state.q.assign(q.data(), q.data() + q.size());
      scene.state.gripper_opening = robot.currentOpening();
      scene.setToolPose(arm->toolPose(q));  // a held part follows the tool
      driver = robot.name();
    } catch (const DriverError& e) {
      return Outcome{Json{{"status", "refused"}, {"reason", e.what()}}, 1};
    }
  }
  PartialOptions options;
  options.seed = static_cast<std::uint64_t>(args.number("seed", 1));
  // What the range finder sees of the clutter: every motion of the portion avoids it, and the
  // plan records it for its validation.
  {
    std::vector<std::string> parts;
    for (const Body& b : scene.bodies()) {
      if (b.role == BodyRole::Part) parts.push_back(b.name);
    }
    scene.sensed = senseOccupancy(scene, options.seed, parts);
  }
  const int modes = static_cast<int>(args.flag("align")) + static_cast<int>(args.has("approach")) +
                    static_cast<int>(args.flag("to-goal")) +
                    static_cast<int>(args.flag("put-down"));
  if (modes != 1) {
    throw InputError("", "--align / --approach / --to-goal / --put-down",
                     "give exactly one request");
  }
  const auto integer = [&](const std::string& key) {
    const double v = args.number(key, std::nan(""));
    if (!std::isfinite(v) || v != std::floor(v) || std::abs(v) > 1e6) {
      throw InputError("", "--" + key, "must be a whole number");
    }
    return static_cast<int>(v);
  };
  std::optional<Task> task;
  if (args.has("task")) task = loadTask(args.require("task"));
  const int step = args.has("step") ? integer("step") : -1;
  Plan plan;
  if (args.flag("align")) {
    AlignRequest request;
    const Eigen::VectorXd axis = args.vector("tool-axis", 6);
    request.tool_axis = Axis{axis.head<3>(), axis.tail<3>()};
    request.part = args.require("part");
    if (args.has("face") == args.has("edge")) {
      throw InputError("", "--face / --edge", "give one of --face N or --edge N");
    }
    request.part_axis = args.has("face") ? faceAxis(scene, request.part, integer("face"))
                                         : edgeAxis(scene, request.part, integer("edge"));
    request.standoff = args.number("standoff", 0.0);
    request.facing = !args.flag("same-direction");
    plan = planAlign(scene, request, options);
  } else if (args.has("approach")) {
    plan = planApproachToGrasp(scene, args.require("approach"), integer("grasp"),
                               task ? &*task : nullptr, step, options);
  } else if (args.flag("to-goal")) {
    if (!task) throw InputError("", "--task", "--to-goal needs the task");
    plan = planToGoal(scene, *task, step, args.flag("release"), options);
  } else {
    std::optional<double> phi;
    if (args.has("phi")) phi = args.number("phi", 0.0);
    plan = planPutDown(scene, integer("placement"), phi, options);
  }
  plan.scene = args.require("scene");
  if (task) plan.task = args.require("task");
  if (plan.status == Plan::Status::Ok) {
    const ValidationReport checked =
        validatePartialPlan(scene, plan, args.flag("to-goal") && task ? &*task : nullptr);
    if (!checked.ok) {
      plan.status = Plan::Status::Failed;
      plan.failed_stage = "validate";
      plan.failure_reason = "the plan does not pass validation: " + checked.problems.front();
      for (const std::string& p : checked.problems)
        plan.rejected.push_back({"validate", "plan", p});
      plan.ops.clear();
    } else {
      plan.metrics.min_clearance = checked.min_clearance;
    }
  }
  if (auto world_out = args.get("scene-out")) {
    // The world the plan was made in (the controller's state with --robot): the scene to
    // execute it in.
    saveScene(scene, *world_out);
    plan.scene = *world_out;
    plan.scene_fingerprint = sceneFingerprint(loadScene(*world_out));
    err << "handey-cli partial: the world it was planned in written to " << *world_out << "\n";
  }
  if (auto out = args.get("out")) {
    savePlan(plan, *out);
    err << "handey-cli partial: plan written to " << *out << "\n";
  }
  err << "handey-cli partial: " << toString(plan.status) << ", " << plan.ops.size()
      << " operation(s)"
      << (plan.status == Plan::Status::Ok
              ? ""
              : " (" + plan.failed_stage + ": " + plan.failure_reason + ")")
      << "\n";
  return Outcome{Json::parse(planToJson(plan)), plan.status == Plan::Status::Ok ? 0 : 1};
}

}  // namespace handey::cli
