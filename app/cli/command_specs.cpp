#include "app/cli/command_specs.hpp"

#include <iomanip>
#include <sstream>

namespace handey::cli {
namespace {
constexpr bool kLight = true;
constexpr bool kFull = false;
}  // namespace

const std::vector<CommandSpec>& commandSpecs() {
  static const std::vector<CommandSpec> table = {
      {"info",
       "--scene S",
       "bodies, roles, robot, gripper and range finder of a scene",
       {"scene"},
       {},
       kLight},
      {"faces",
       "(--scene S --part NAME | --mesh FILE [--scale s])",
       "planar faces, edges, volume and centre of mass of a part or a mesh",
       {"scene", "part", "mesh", "scale"},
       {},
       kLight},
      {"fk",
       "--scene S [--q q1,...,q6]",
       "forward kinematics: the tool link's pose and every link's pose in the world",
       {"scene", "q"},
       {},
       kLight},
      {"ik",
       "--scene S --pose x,y,z,roll,pitch,yaw",
       "inverse kinematics: every branch inside the joint limits for a tool-link pose",
       {"scene", "pose"},
       {},
       kLight},
      {"collide",
       "--scene S [--q q1,...,q6] [--gripper W] [--held NAME]",
       "colliding pairs of arm, gripper and held part with the modelled world; clearance",
       {"scene", "q", "gripper", "held"},
       {},
       kLight},
      {"render-depth",
       "--scene S --out D.png --camera C.json [--seed N] [--noise SIGMA] [--no-clutter]"
       " [--nonlinearity K] [--scale-error S] [--move BODY --motion x,y,z,r,p,y]",
       "simulated range-finder depth map (16-bit PNG, depth in mm x depth_scale) and BOP camera "
       "JSON; --move renders with a body moved by a rigid motion (a second look)",
       {"scene", "out", "camera", "seed", "noise", "nonlinearity", "scale-error", "move", "motion"},
       {"no-clutter"},
       kFull},
      {"calibrate-range",
       "--input CAL.json",
       "range non-linearity and scale error from depth maps of known planes (see README)",
       {"input"},
       {},
       kFull},
      {"calibrate-sensor",
       "--scene S --input CAL.json",
       "range finder pose in the world from a target on the tool seen at several configurations",
       {"scene", "input"},
       {},
       kFull},
      {"solve",
       "--scene S --task T [--step K]",
       "the final location of A from the relations of a task step, with free DOF and conflicts",
       {"scene", "task", "step"},
       {},
       kLight},
      {"locate",
       "--scene S --part NAME (--depth D.png --camera C.json [--image-id N] | --bop-scene DIR"
       " --image-id N | --cloud X.pcd)"
       " [--frame scene|plane|camera] [--no-region]"
       " [--resting] [--occupancy] [--second-depth D2.png --second-camera C2.json --second-motion"
       " x,y,z,r,p,y]",
       "finds the part in a depth map: pose in the camera and the world, score, matched edges "
       "(the camera file Handey's, BOP's camera.json, or BOP's scene_camera.json with "
       "--image-id; without extrinsics the camera is where the scene's range finder is); "
       "with a cloud, the world is built on the support plane the map shows, the V-area above "
       "it (--frame plane, the default), or is the scene's for a cloud its range finder took "
       "(--frame scene); "
       "when the map leaves poses open, the turn for a second look, and with its map the answer; "
       "--occupancy: the boxes of what else the map shows (the planner's obstacles)",
       {"scene", "part", "depth", "camera", "image-id", "bop-scene", "cloud", "frame", "seed",
        "second-depth", "second-camera", "second-motion"},
       {"no-region", "resting", "occupancy"},
       kFull},
      {"segment",
       "(--cloud X.pcd | --depth D.png --camera C.json [--image-id N] [--scene S])",
       "a capture without any model: the support plane (the table), the world frame built on it "
       "(z = 0 on the table), and each object standing on it with its bounding box and whether a "
       "box explains it",
       {"cloud", "depth", "camera", "image-id", "scene"},
       {},
       kFull},
      {"grasps",
       "--scene S --part NAME [--task T [--step K]] [--depth D.png --camera C.json"
       " [--image-id N]]"
       " [--approaches N]",
       "candidate grasps with validity, reason, grasping range and approach; with a task the "
       "assembly back-projected; with a depth map the approach paths of the first N valid",
       {"scene", "part", "task", "step", "depth", "camera", "image-id", "approaches"},
       {},
       kFull},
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
       kFull,
       {"locate", "motion", "plan"}},
      {"placements",
       "--scene S --part NAME",
       "stable placements of a part on the table: margins, faces touching, fit in the regrasp area",
       {"scene", "part"},
       {},
       kLight},
      {"regrasp",
       "--scene S --task T [--step K] [--resolution DEG]",
       "put-downs and pick-ups from a grasp that picks the part up to one that permits step K",
       {"scene", "task", "step", "resolution"},
       {},
       kFull},
      {"plan",
       "--scene S --task T [--depth D.png --camera C.json [--image-id N]] [--seed N]",
       "the interpreter: a task becomes a plan of sensing, motions and gripper operations",
       {"scene", "task", "depth", "camera", "image-id", "seed"},
       {},
       kFull},
      {"validate",
       "--scene S --plan P",
       "re-checks a plan in the scene: collisions, joint limits, continuity, gripper states, "
       "final poses (exit 1 with the problems)",
       {"scene", "plan"},
       {},
       kFull},
      {"execute",
       "--scene S --plan P (--approve | --approved-digest D) [--robot HOST:PORT "
       "[--token-file F] [--time-scale X] [--allow-remote]] [--out RESULT.scene.json]",
       "runs an approved plan on the simulated robot, or on a controller over the robot link "
       "(--robot; token from --token-file or $HANDEY_ROBOT_TOKEN); --approved-digest binds the "
       "approval to the plan_digest validate printed, so an edited plan file is refused; --out "
       "writes the resulting scene",
       {"scene", "plan", "out", "robot", "token-file", "time-scale", "approved-digest"},
       {"approve", "allow-remote"},
       kFull},
      {"monitor",
       "--scene S --task T (--teleop LOG.jsonl | --robot HOST:PORT [--token-file F]"
       " [--allow-remote] [--duration s] [--rate Hz]) [--clearance m] [--seed N] [--depth D.png"
       " --camera C.json [--image-id N]]",
       "replays a teleoperation log ({time, q, gripper} a line) through the monitor, or with "
       "--robot watches the controller's reported states at --rate (50) for --duration (5 s) "
       "without taking its arm; prints the alarm timeline as JSON lines (raised and cleared, "
       "with reasons; with --robot each with the latency from the state to it, and a summary); "
       "the clutter the range finder sees (simulated with the seed, or the given map) counts as "
       "an obstacle",
       {"scene", "task", "teleop", "clearance", "seed", "depth", "camera", "image-id", "robot",
        "token-file", "duration", "rate"},
       {"allow-remote"},
       kFull},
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
       kFull},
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
       kFull},
      {"motion",
       "--scene S --from q1,...,q6 --to q1,...,q6 [--planner handey|ompl:RRTConnect|...]"
       " [--held NAME] [--gripper W] [--seed N] [--time-limit s] [--no-fallback]",
       "collision-free joint path between two configurations, timed within the joint limits",
       {"scene", "from", "to", "planner", "held", "gripper", "seed", "time-limit"},
       {"no-fallback"},
       kFull},
  };
  return table;
}

void printUsage(std::ostream& err) {
  // Composed first and written once: standard error is unbuffered.
  std::ostringstream text;
  text << "usage: handey-cli COMMAND [options] [--out FILE]\n\n"
          "Prints JSON on standard output (or into --out FILE), messages on standard error.\n"
          "Exit codes: 0 success, 1 valid input without a solution, 2 bad input or usage.\n\n"
          "commands:\n";
  for (const auto& c : commandSpecs()) {
    text << "  " << std::left << std::setw(16) << c.name << " " << c.usage << "\n"
         << "  " << std::setw(16) << ""
         << " " << c.summary << "\n";
  }
  text << "\nJoint vectors are one argument: --q 0,-1.57,1.57,0,0,0; poses --pose "
          "x,y,z,roll,pitch,yaw\n"
          "(metres, radians, R = Rz(yaw) Ry(pitch) Rx(roll)).\n";
  err << text.str();
}

const CommandSpec* findCommand(const std::string& name) {
  for (const CommandSpec& c : commandSpecs()) {
    if (c.name == name) return &c;
  }
  return nullptr;
}

}  // namespace handey::cli
