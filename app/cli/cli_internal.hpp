#pragma once
// Shared plumbing of the handey-cli commands (internal: only app/cli/*.cpp include it).

#include <Eigen/Core>
#include <functional>
#include <map>
#include <optional>
#include <ostream>
#include <set>
#include <string>
#include <vector>

#include "core/collision/collision_world.hpp"
#include "core/common/json_internal.hpp"
#include "core/common/pose.hpp"
#include "core/exec/network_robot.hpp"
#include "core/perception/depth_map.hpp"
#include "core/task/plan.hpp"
#include "core/world/scene.hpp"

namespace handey::cli {

/// Parsed command line: `handey-cli COMMAND [--key value | --flag]...`.
class Args {
 public:
  Args(std::string command, std::map<std::string, std::string> options, std::set<std::string> flags)
      : command_(std::move(command)), options_(std::move(options)), flags_(std::move(flags)) {}

  const std::string& command() const { return command_; }
  bool has(const std::string& key) const { return options_.count(key) > 0; }
  bool flag(const std::string& key) const { return flags_.count(key) > 0; }
  /// The value of --key; throws InputError("", "--key", "missing") when absent.
  const std::string& require(const std::string& key) const;
  std::optional<std::string> get(const std::string& key) const;
  /// A comma-separated list of exactly `size` finite numbers (any size when size < 0).
  Eigen::VectorXd vector(const std::string& key, int size = -1) const;
  double number(const std::string& key, double fallback) const;
  /// --pose x,y,z,roll,pitch,yaw.
  Pose pose(const std::string& key) const;
  /// Rejects options and flags that the command does not take.
  void allow(const std::set<std::string>& option_keys,
             const std::set<std::string>& flag_keys = {}) const;

 private:
  std::string command_;
  std::map<std::string, std::string> options_;
  std::set<std::string> flags_;
};

/// The depth map of --depth (a 16-bit PNG) and --camera (Handey's camera JSON, BOP's
/// camera.json, or BOP's scene_camera.json with --image-id N), placed in the world by the
/// camera file or, when it has no extrinsics, where the scene's range finder is.
DepthMap readDepthArgs(const Args& args, const Scene& scene, const std::string& depth_key = "depth",
                       const std::string& camera_key = "camera");

/// What a command gives back: the JSON document and the exit code (0 success, 1 no solution).
struct Outcome {
  Json json;
  int exit_code = 0;
  /// Print `json` (an array) as JSON lines, one compact element per line (e.g. an alarm
  /// timeline a program follows line by line).
  bool json_lines = false;
};

struct Command {
  std::string name;
  std::string usage;    ///< e.g. "--scene S [--part NAME | --mesh FILE]"
  std::string summary;  ///< one line
  std::set<std::string> options;
  std::set<std::string> flags;
  std::function<Outcome(const Args&, std::ostream& err)> run;
  /// When not empty, the first word after the command must be one of these (`bench locate`);
  /// the command reads it as the option "subcommand".
  std::set<std::string> subcommands = {};
};

/// Every command, in the order `help` lists them (command_specs.cpp), with the run functions
/// of this library (runners()).
const std::vector<Command>& commands();
/// The run function of each command this library runs: entry_light.cpp or entry_full.cpp.
using RunFunction = Outcome (*)(const Args&, std::ostream& err);
const std::map<std::string, RunFunction>& runners();

/// The body `name` of the scene (--part), which must have the role part. Throws InputError
/// naming the scene file and --part otherwise.
const Body& requirePart(const Scene& scene, const std::string& scene_path, const std::string& name);

/// The part carried (--held NAME: held where it is relative to the tool at q, as if just
/// grasped, unless the scene says it is held), or the scene's held part, or none.
std::optional<HeldPart> heldPart(const Args& args, const Scene& scene, const ArmModel& arm,
                                 const Eigen::VectorXd& q);

/// The plan's task file: as written, else relative to the plan file's folder; InputError
/// naming the plan and "task" when neither exists.
std::string planTaskPath(const Plan& plan, const std::string& plan_path);

/// The robot link's options from --robot HOST:PORT, --token-file F (else $HANDEY_ROBOT_TOKEN),
/// --time-scale and --allow-remote. Throws InputError naming the option.
NetworkRobotOptions linkOptions(const Args& args);
/// Throws InputError (exit 2) when the plan names a part that is not a part of the scene (a
/// plan made for another scene). A plan for this scene made before it changed is stale, which
/// validate and execute report instead (exit 1).
void requirePlanMatchesScene(const Plan& plan, const Scene& scene, const std::string& plan_path,
                             const std::string& scene_path);
/// The scene (--scene) and the plan (--plan) of validate and execute, the plan checked to be
/// made for this scene (requirePlanMatchesScene).
struct ScenePlan {
  Scene scene;
  Plan plan;
  std::string plan_path;
};
ScenePlan loadScenePlan(const Args& args);
/// True when some of the world points project into the camera's image, in front of it.
bool anyInView(const std::vector<Eigen::Vector3d>& world_points, const CameraModel& camera);

// The commands (one file each: core/cli/command_<name>.cpp).
Outcome runInfo(const Args& args, std::ostream& err);
Outcome runFaces(const Args& args, std::ostream& err);
Outcome runSolve(const Args& args, std::ostream& err);
Outcome runFk(const Args& args, std::ostream& err);
Outcome runIk(const Args& args, std::ostream& err);
Outcome runCollide(const Args& args, std::ostream& err);
Outcome runMotion(const Args& args, std::ostream& err);
Outcome runPlacements(const Args& args, std::ostream& err);
Outcome runRegrasp(const Args& args, std::ostream& err);
Outcome runPlan(const Args& args, std::ostream& err);
Outcome runBenchPlan(const Args& args, std::ostream& err);
Outcome runValidate(const Args& args, std::ostream& err);
Outcome runExecute(const Args& args, std::ostream& err);
Outcome runMonitor(const Args& args, std::ostream& err);
Outcome runJog(const Args& args, std::ostream& err);
Outcome runPartial(const Args& args, std::ostream& err);
Outcome runRenderDepth(const Args& args, std::ostream& err);
Outcome runCalibrateRange(const Args& args, std::ostream& err);
Outcome runCalibrateSensor(const Args& args, std::ostream& err);
Outcome runLocate(const Args& args, std::ostream& err);
Outcome runSegment(const Args& args, std::ostream& err);
Outcome runBench(const Args& args, std::ostream& err);
Outcome runGrasps(const Args& args, std::ostream& err);

}  // namespace handey::cli
