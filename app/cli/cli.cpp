#include "app/cli/cli.hpp"

#include <cmath>
#include <filesystem>
#include <iomanip>
#include <sstream>

#include "app/cli/cli_internal.hpp"
#include "core/common/atomic_file.hpp"
#include "core/common/error.hpp"
#include "core/world/scene_file.hpp"

namespace handey {
namespace cli {

const std::string& Args::require(const std::string& key) const {
  auto it = options_.find(key);
  if (it == options_.end()) throw InputError("", "--" + key, "required option is missing");
  return it->second;
}

const Body& requirePart(const Scene& scene, const std::string& scene_path,
                        const std::string& name) {
  const Body* body = scene.findBody(name);
  if (body == nullptr) throw InputError(scene_path, "--part", "no body named '" + name + "'");
  if (body->role != BodyRole::Part) {
    throw InputError(scene_path, "--part", "body '" + name + "' is not a part (role part)");
  }
  return *body;
}

std::string planTaskPath(const Plan& plan, const std::string& plan_path) {
  namespace fs = std::filesystem;
  if (plan.task.empty()) throw InputError(plan_path, "task", "the plan names no task file");
  if (fs::exists(plan.task)) return plan.task;
  const fs::path beside = fs::path(plan_path).parent_path() / plan.task;
  if (fs::path(plan.task).is_relative() && fs::exists(beside)) return beside.string();
  throw InputError(plan_path, "task",
                   "task file '" + plan.task + "' not found (as written, nor beside the plan)");
}

void requirePlanMatchesScene(const Plan& plan, const Scene& scene, const std::string& plan_path,
                             const std::string& scene_path) {
  const auto require = [&](const std::string& part, const std::string& field) {
    const Body* body = scene.findBody(part);
    if (body == nullptr || body->role != BodyRole::Part) {
      throw InputError(plan_path, field,
                       "'" + part + "' is not a part of " + scene_path +
                           ": the plan was made for another scene");
    }
  };
  for (size_t k = 0; k < plan.task_steps.size(); ++k) {
    require(plan.task_steps[k].part, "task_steps[" + std::to_string(k) + "].part");
  }
  for (size_t k = 0; k < plan.ops.size(); ++k) {
    if (!plan.ops[k].part.empty())
      require(plan.ops[k].part, "steps[" + std::to_string(k) + "].part");
  }
}

ScenePlan loadScenePlan(const Args& args) {
  const std::string& scene_path = args.require("scene");
  ScenePlan out{loadScene(scene_path), Plan{}, args.require("plan")};
  out.plan = loadPlan(out.plan_path);
  requirePlanMatchesScene(out.plan, out.scene, out.plan_path, scene_path);
  return out;
}

std::optional<HeldPart> heldPart(const Args& args, const Scene& scene, const ArmModel& arm,
                                 const Eigen::VectorXd& q) {
  if (auto name = args.get("held")) {
    const Body* body = scene.findBody(*name);
    if (!body)
      throw InputError(scene.source, "--held", "no body named '" + *name + "' in the scene");
    if (body->role != BodyRole::Part) {
      throw InputError(scene.source, "--held",
                       "'" + *name + "' is " + (body->role == BodyRole::Obstacle ? "an " : "") +
                           toString(body->role) + ", not a part");
    }
    // Held where it is now relative to the tool (as if just grasped), unless the scene holds it.
    const Pose in_tool =
        scene.held() == *name ? scene.heldInTool() : Pose(arm.toolPose(q).inverse() * body->pose);
    return HeldPart{*name, in_tool};
  }
  if (scene.held()) return HeldPart{*scene.held(), scene.heldInTool()};
  return std::nullopt;
}

bool anyInView(const std::vector<Eigen::Vector3d>& world_points, const CameraModel& camera) {
  const Pose world_to_camera = camera.pose.inverse();
  for (const Eigen::Vector3d& p : world_points) {
    const Eigen::Vector3d c = world_to_camera * p;
    if (c.z() <= 0) continue;
    const Eigen::Vector2d uv = camera.project(c);
    if (uv.x() >= 0 && uv.y() >= 0 && uv.x() <= camera.width - 1 && uv.y() <= camera.height - 1)
      return true;
  }
  return false;
}

std::optional<std::string> Args::get(const std::string& key) const {
  auto it = options_.find(key);
  if (it == options_.end()) return std::nullopt;
  return it->second;
}

Eigen::VectorXd Args::vector(const std::string& key, int size) const {
  const std::string& text = require(key);
  std::vector<double> values;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    size_t used = 0;
    double v = 0.0;
    try {
      v = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    // Skip trailing blanks so "1, 2" is accepted but "1x" is not.
    while (used < item.size() && std::isspace(static_cast<unsigned char>(item[used]))) ++used;
    if (item.empty() || used != item.size()) {
      throw InputError("", "--" + key, "'" + item + "' is not a number (in '" + text + "')");
    }
    if (!std::isfinite(v)) {
      throw InputError("", "--" + key, "'" + item + "' is not a finite number");
    }
    values.push_back(v);
  }
  if (!text.empty() && text.back() == ',') {
    throw InputError("", "--" + key, "trailing comma in '" + text + "'");
  }
  if (size >= 0 && static_cast<int>(values.size()) != size) {
    throw InputError("", "--" + key,
                     "expected " + std::to_string(size) + " comma-separated numbers, got " +
                         std::to_string(values.size()) + " ('" + text + "')");
  }
  return Eigen::Map<Eigen::VectorXd>(values.data(), static_cast<Eigen::Index>(values.size()));
}

double Args::number(const std::string& key, double fallback) const {
  if (!has(key)) return fallback;
  return vector(key, 1)(0);
}

Pose Args::pose(const std::string& key) const {
  const Eigen::VectorXd v = vector(key, 6);
  return poseFromXyzRpy(v.head<3>(), v.tail<3>());
}

void Args::allow(const std::set<std::string>& option_keys,
                 const std::set<std::string>& flag_keys) const {
  for (const auto& [key, value] : options_) {
    if (!option_keys.count(key) && key != "out") {
      throw InputError("", "--" + key, "unknown option for '" + command_ + "'");
    }
  }
  for (const auto& key : flags_) {
    if (!flag_keys.count(key)) {
      throw InputError("", "--" + key, "unknown flag for '" + command_ + "'");
    }
  }
}

namespace {

void printUsage(std::ostream& err) {
  err << "usage: handey-cli COMMAND [options] [--out FILE]\n\n"
         "Prints JSON on standard output (or into --out FILE), messages on standard error.\n"
         "Exit codes: 0 success, 1 valid input without a solution, 2 bad input or usage.\n\n"
         "commands:\n";
  for (const auto& c : commands()) {
    err << "  " << std::left << std::setw(16) << c.name << " " << c.usage << "\n"
        << "  " << std::setw(16) << ""
        << " " << c.summary << "\n";
  }
  err << "\nJoint vectors are one argument: --q 0,-1.57,1.57,0,0,0; poses --pose "
         "x,y,z,roll,pitch,yaw\n"
         "(metres, radians, R = Rz(yaw) Ry(pitch) Rx(roll)).\n";
}

}  // namespace
}  // namespace cli

int runCli(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  using namespace cli;
  if (argv.empty() || argv[0] == "help" || argv[0] == "--help" || argv[0] == "-h") {
    printUsage(err);
    return argv.empty() ? 2 : 0;
  }
  const Command* command = nullptr;
  for (const auto& c : commands()) {
    if (c.name == argv[0]) command = &c;
  }
  if (!command) {
    err << "handey-cli: unknown command '" << argv[0] << "' (see handey-cli help)\n";
    return 2;
  }
  try {
    std::map<std::string, std::string> options;
    std::set<std::string> flags;
    size_t first = 1;
    const bool asks_help = argv.size() >= 2 && (argv[1] == "--help" || argv[1] == "-h");
    if (!command->subcommands.empty() && !asks_help) {
      std::string known;
      for (const auto& sub : command->subcommands) known += (known.empty() ? "" : ", ") + sub;
      if (argv.size() < 2 || !command->subcommands.count(argv[1])) {
        throw InputError("", command->name,
                         "needs one of: " + known + " (e.g. handey-cli " + command->name + " " +
                             *command->subcommands.begin() + " ...)");
      }
      options["subcommand"] = argv[1];
      first = 2;
    }
    for (size_t i = first; i < argv.size(); ++i) {
      const std::string& word = argv[i];
      if (word == "--help" || word == "-h") {
        err << "usage: handey-cli " << command->name << " " << command->usage << "\n"
            << command->summary << "\n";
        return 0;
      }
      if (word.rfind("--", 0) != 0 || word.size() < 3) {
        throw InputError("", word, "unexpected argument (options are --key value)");
      }
      const std::string key = word.substr(2);
      if (command->flags.count(key)) {
        flags.insert(key);
        continue;
      }
      if (i + 1 >= argv.size()) throw InputError("", word, "needs a value");
      if (options.count(key)) throw InputError("", word, "given twice");
      options[key] = argv[++i];
    }
    Args args(command->name, std::move(options), std::move(flags));
    args.allow(command->options, command->flags);
    Outcome outcome = command->run(args, err);
    std::string text;
    if (outcome.json_lines) {
      for (const Json& line : outcome.json) text += line.dump() + "\n";
    } else {
      text = formatJson(outcome.json);
    }
    // A command that writes its own file under --out (render-depth) prints its JSON instead.
    if (auto file = args.get("out"); file && !command->options.count("out")) {
      writeFileAtomically(*file, text);
    } else {
      out << text << std::flush;
      // Output to a full disk or a closed pipe is lost: said, and not an exit 0.
      if (!out) {
        err << "handey-cli " << command->name
            << ": cannot write the result to standard output (a full disk or a closed pipe?)\n";
        return 2;
      }
    }
    return outcome.exit_code;
  } catch (const InputError& e) {
    err << "handey-cli " << command->name << ": " << e.what() << "\n";
    return 2;
  } catch (const nlohmann::json::exception& e) {
    err << "handey-cli " << command->name << ": " << e.what() << "\n";
    return 2;
  } catch (const std::invalid_argument& e) {
    // A non-finite number on its way out: a bug, but the user still gets a message, not a crash.
    err << "handey-cli " << command->name << ": internal error: " << e.what() << "\n";
    return 2;
  }
}

namespace cli {

const std::vector<Command>& commands() {
  static const std::vector<Command> table = {
      {"info",
       "--scene S",
       "bodies, roles, robot, gripper and range finder of a scene",
       {"scene"},
       {},
       runInfo},
      {"faces",
       "(--scene S --part NAME | --mesh FILE [--scale s])",
       "planar faces, edges, volume and centre of mass of a part or a mesh",
       {"scene", "part", "mesh", "scale"},
       {},
       runFaces},
      {"fk",
       "--scene S [--q q1,...,q6]",
       "forward kinematics: the tool link's pose and every link's pose in the world",
       {"scene", "q"},
       {},
       runFk},
      {"ik",
       "--scene S --pose x,y,z,roll,pitch,yaw",
       "inverse kinematics: every branch inside the joint limits for a tool-link pose",
       {"scene", "pose"},
       {},
       runIk},
      {"collide",
       "--scene S [--q q1,...,q6] [--gripper W] [--held NAME]",
       "colliding pairs of arm, gripper and held part with the modelled world; clearance",
       {"scene", "q", "gripper", "held"},
       {},
       runCollide},
      {"render-depth",
       "--scene S --out D.png --camera C.json [--seed N] [--noise SIGMA] [--no-clutter]"
       " [--nonlinearity K] [--scale-error S] [--move BODY --motion x,y,z,r,p,y]",
       "simulated range-finder depth map (16-bit PNG, depth in mm x depth_scale) and BOP camera "
       "JSON; --move renders with a body moved by a rigid motion (a second look)",
       {"scene", "out", "camera", "seed", "noise", "nonlinearity", "scale-error", "move", "motion"},
       {"no-clutter"},
       runRenderDepth},
      {"calibrate-range",
       "--input CAL.json",
       "range non-linearity and scale error from depth maps of known planes (see README)",
       {"input"},
       {},
       runCalibrateRange},
      {"calibrate-sensor",
       "--scene S --input CAL.json",
       "range finder pose in the world from a target on the tool seen at several configurations",
       {"scene", "input"},
       {},
       runCalibrateSensor},
      {"solve",
       "--scene S --task T [--step K]",
       "the final location of A from the relations of a task step, with free DOF and conflicts",
       {"scene", "task", "step"},
       {},
       runSolve},
      {"locate",
       "--scene S --part NAME (--depth D.png --camera C.json | --cloud X.pcd) [--no-region]"
       " [--resting] [--occupancy] [--second-depth D2.png --second-camera C2.json --second-motion"
       " x,y,z,r,p,y]",
       "finds the part in a depth map: pose in the camera and the world, score, matched edges; "
       "when the map leaves poses open, the turn for a second look, and with its map the answer; "
       "--occupancy: the boxes of what else the map shows (the planner's obstacles)",
       {"scene", "part", "depth", "camera", "cloud", "seed", "second-depth", "second-camera",
        "second-motion"},
       {"no-region", "resting", "occupancy"},
       runLocate},
      {"grasps",
       "--scene S --part NAME [--task T [--step K]] [--depth D.png --camera C.json]"
       " [--approaches N]",
       "candidate grasps with validity, reason, grasping range and approach; with a task the "
       "assembly back-projected; with a depth map the approach paths of the first N valid",
       {"scene", "part", "task", "step", "depth", "camera", "approaches"},
       {},
       runGrasps},
      {"bench",
       "locate --scene S [--count N] [--ppf-count M] [--seed N] [--free-pose] [--no-second-look]\n"
       "  | motion (--mbm DIR [--per-scenario N] [--scenarios a,b] | --scene S [--count N]"
       " [--held]) [--planners handey,ompl:RRTConnect] [--time-limit s] [--seed N] [--per-trial]\n"
       "  | plan [--suite models/bench/suite.json] [--seed N]\n"
       "  | plan --generate N [--seed S] [--arms puma,ur5,abb] [--write DIR] [--models DIR]"
       " [--shared-data DIR]",
       "localization benchmark on generated scenes, with the OpenCV PPF baseline; gross-motion "
       "benchmark on the MotionBenchMaker problems or random workcell queries, against OMPL; "
       "the interpreter on the bundled task suite, or on N generated tasks re-checked against "
       "their truth (--write: each task's scene, meshes and task file, to reproduce it with plan)",
       {"scene", "count", "ppf-count", "seed", "out", "subcommand", "mbm", "per-scenario",
        "scenarios", "planners", "time-limit", "suite", "generate", "arms", "write", "models",
        "shared-data"},
       {"free-pose", "no-second-look", "held", "per-trial"},
       runBench,
       {"locate", "motion", "plan"}},
      {"placements",
       "--scene S --part NAME",
       "stable placements of a part on the table: margins, faces touching, fit in the regrasp area",
       {"scene", "part"},
       {},
       runPlacements},
      {"regrasp",
       "--scene S --task T [--step K] [--resolution DEG]",
       "put-downs and pick-ups from a grasp that picks the part up to one that permits step K",
       {"scene", "task", "step", "resolution"},
       {},
       runRegrasp},
      {"plan",
       "--scene S --task T [--depth D.png --camera C.json] [--seed N]",
       "the interpreter: a task becomes a plan of sensing, motions and gripper operations",
       {"scene", "task", "depth", "camera", "seed"},
       {},
       runPlan},
      {"validate",
       "--scene S --plan P",
       "re-checks a plan in the scene: collisions, joint limits, continuity, gripper states, "
       "final poses (exit 1 with the problems)",
       {"scene", "plan"},
       {},
       runValidate},
      {"execute",
       "--scene S --plan P (--approve | --approved-digest D) [--robot HOST:PORT "
       "[--token-file F] [--time-scale X] [--allow-remote]] [--out RESULT.scene.json]",
       "runs an approved plan on the simulated robot, or on a controller over the robot link "
       "(--robot; token from --token-file or $HANDEY_ROBOT_TOKEN); --approved-digest binds the "
       "approval to the plan_digest validate printed, so an edited plan file is refused; --out "
       "writes the resulting scene",
       {"scene", "plan", "out", "robot", "token-file", "time-scale", "approved-digest"},
       {"approve", "allow-remote"},
       runExecute},
      {"monitor",
       "--scene S --task T (--teleop LOG.jsonl | --robot HOST:PORT [--token-file F]"
       " [--allow-remote] [--duration s] [--rate Hz]) [--clearance m] [--seed N] [--depth D.png"
       " --camera C.json]",
       "replays a teleoperation log ({time, q, gripper} a line) through the monitor, or with "
       "--robot watches the controller's reported states at --rate (50) for --duration (5 s) "
       "without taking its arm; prints the alarm timeline as JSON lines (raised and cleared, "
       "with reasons; with --robot each with the latency from the state to it, and a summary); "
       "the clutter the range finder sees (simulated with the seed, or the given map) counts as "
       "an obstacle",
       {"scene", "task", "teleop", "clearance", "seed", "depth", "camera", "robot", "token-file",
        "duration", "rate"},
       {"allow-remote"},
       runMonitor},
      {"jog",
       "--scene S [--q q1,...,q6] [--gripper W] [--held NAME] (--joint N|NAME [--speed f] |"
       " --twist vx,vy,vz,wx,wy,wz [--frame tool|world]) [--duration s] [--dt s]"
       " [--stop-distance m] [--approach BODY] [--robot HOST:PORT [--token-file F]"
       " [--allow-remote]]",
       "jogs one joint or the tool point in control steps (damped least squares near "
       "singularities, stops before contact); prints the trajectory and the reasons; with "
       "--robot the steps are streamed to the controller in real time as servo speeds (its "
       "deadman stops the arm when they stop), then a stop, and its reported states",
       {"scene", "q", "gripper", "held", "joint", "speed", "twist", "frame", "duration", "dt",
        "stop-distance", "approach", "robot", "token-file"},
       {"allow-remote"},
       runJog},
      {"partial",
       "--scene S [--q ...] [--gripper W] [--held NAME] (--align --tool-axis px,py,pz,dx,dy,dz"
       " --part B (--face N | --edge N) [--standoff m] [--same-direction] | --approach PART"
       " --grasp N [--task T [--step K]] | --to-goal --task T [--step K] [--release] |"
       " --put-down --placement N [--phi rad]) [--seed N] [--out P.plan.json]"
       " [--scene-out W.scene.json] [--robot HOST:PORT [--token-file F] [--allow-remote]]",
       "plans a portion of a task from the current state (align the tool with an axis, the "
       "approach of a grasp, the held part to its goal, a put-down at a regrasp placement); "
       "with --robot the state is the connected controller's (after a jog); --scene-out "
       "writes the world it was planned in, to execute the plan in",
       {"scene", "q",        "gripper",  "held",      "tool-axis", "part",      "face",
        "edge",  "standoff", "approach", "grasp",     "task",      "step",      "placement",
        "phi",   "seed",     "out",      "scene-out", "robot",     "token-file"},
       {"align", "same-direction", "to-goal", "release", "put-down", "allow-remote"},
       runPartial},
      {"motion",
       "--scene S --from q1,...,q6 --to q1,...,q6 [--planner handey|ompl:RRTConnect|...]"
       " [--held NAME] [--gripper W] [--seed N] [--time-limit s] [--no-fallback]",
       "collision-free joint path between two configurations, timed within the joint limits",
       {"scene", "from", "to", "planner", "held", "gripper", "seed", "time-limit"},
       {"no-fallback"},
       runMotion},
  };
  return table;
}

}  // namespace cli
}  // namespace handey
