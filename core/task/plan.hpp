#pragma once
// A plan: what the interpreter makes of a task (file format "handey-plan/1", *.plan.json): the
// robot operations in order (sense, move, open, close, affix, unfix), each move with its timed
// joint path, plus what was decided on the way (located pose, grasp, regrasps), the metrics and
// the timings, or, for a failed plan, the stage that failed and every rejected candidate.

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/common/contract.hpp"
#include "core/common/pose.hpp"
#include "core/world/sensed.hpp"

namespace handey {

/// How far (m, any point of the held part) from a move's end a listed contact is allowed.
constexpr double kContactReach = 0.003;

struct PlanOp {
  enum class Kind { Sense, Move, Open, Close, Affix, Unfix };
  Kind kind = Kind::Move;
  int task_step = 0;    ///< index of the task step this operation belongs to
  std::string purpose;  ///< e.g. "to the V-area", "approach", "depart", "to the goal", "insert"
  std::string part;     ///< sense: the part located; affix/unfix: the part; move: the part held
  // --- move ---
  std::vector<Eigen::VectorXd> path;  ///< joint waypoints, start first
  std::vector<double> times;          ///< seconds from the move's start, one per waypoint
  std::string planner;                ///< who made the path ("handey", "ompl:RRTConnect", "line")
  double opening = 0.0;               ///< move: the gripper's opening during it; open/close: after
  /// move: the part held during it, in the tool frame; affix: the part's pose in the tool frame.
  Pose held_in_tool = Pose::Identity();
  /// Bodies the held part may touch at the move's first or last waypoint (resting on the table,
  /// pressed against B): the pair (held part, body) is not checked within kContactReach of
  /// travel from that end.
  std::vector<std::string> contacts;
  /// Which end of the move the contacts are at, where they may overlap within kContactReach
  /// (the contact rule, core/task/contact_rule.hpp): the first waypoint (a lift), the last (an
  /// insertion), neither (a slide along a wall), or either (plans that do not say).
  enum class ContactEnd { Either, First, Last, None };
  ContactEnd contact_end = ContactEnd::Either;
  // --- sense: the pose found; unfix: where the part is left (world) ---
  Pose pose = Pose::Identity();
  double score = 0.0;  ///< sense: the localizer's score
};
const char* toString(PlanOp::Kind kind);

/// A candidate the interpreter rejected, with the reason in words.
/// What was decided for one step of the task.
struct PlannedStep {
  int index = 0;
  std::string part;                      ///< A
  std::string on;                        ///< B
  Pose final_pose = Pose::Identity();    ///< where A goes (world), from the relations
  Pose located_pose = Pose::Identity();  ///< where A was found (world)
  double located_score = 0.0;
  /// Other distinct poses that explain the map as well (a half turn whose telling detail is
  /// hidden), and what a second look would do about them ("" when there are none).
  int located_alternatives = 0;
  std::string located_note;
  int grasp = -1;  ///< index in the part's grasp list used to assemble
  double grasp_theta = 0.0;
  int regrasps = 0;
  /// The cost the choice was made by: duration (s) then minimum clearance (m).
  double cost_duration = 0.0;
  double cost_clearance = 0.0;
  /// What the range finder saw of the unmodelled clutter at this step's sense, which every move
  /// of the step avoids and validation checks again (none: a plan portion made without a map).
  std::optional<SensedOccupancy> sensed;
};

struct PlanMetrics {
  double duration_s = 0.0;     ///< from the time parameterization of every move
  double joint_travel = 0.0;   ///< sum over moves of the joint path length (rad)
  double min_clearance = 0.0;  ///< smallest clearance over the moves' waypoints (m)
};

struct Plan {
  enum class Status { Ok, Failed };
  Status status = Status::Failed;
  std::string source;  ///< file it came from (for messages), "" when made in memory
  std::string scene;   ///< the scene file planned in (as given)
  std::string task;    ///< the task file
  /// Digest of the world the plan was made in (see sceneFingerprint): a plan whose world has
  /// changed since is stale.
  std::string scene_fingerprint;
  /// Digest of the task's content the plan was made for (see taskFingerprint): an edited task
  /// (a relation deleted, a face changed) withdraws the plan's approval. Empty for a portion of
  /// a task (the partially automatic mode), which has none.
  std::string task_fingerprint;
  uint64_t seed = 1;
  std::vector<PlannedStep> task_steps;
  /// What the range finder saw, for every step that does not record its own (a portion of a
  /// task, planned by the partially automatic mode).
  std::optional<SensedOccupancy> sensed;
  std::vector<PlanOp> ops;
  PlanMetrics metrics;
  // --- failed plans ---
  std::string failed_stage;  ///< "relations", "sense", "locate", "grasp", "regrasp", ...
  /// The stage contract's status: Ok, Cancelled (failed_stage "cancelled"), Timeout
  /// ("timeout"), or NoSolution (any other failure: valid input, no plan).
  StageStatus outcome() const;
  std::string failure_reason;
  std::vector<Rejection> rejected;
  /// Milliseconds per stage ("relations", "sense", "locate", "grasps", "motion", "regrasp",
  /// "validate") and "total".
  std::vector<std::pair<std::string, double>> timing_ms;
};
const char* toString(Plan::Status status);

/// Writes and reads plan files. Reading throws InputError naming the file and the field for
/// malformed or truncated JSON, an unknown format, op kind or key, a path whose waypoints do
/// not have 6 finite joints, times that are not one per waypoint and non-decreasing.
std::string planToJson(const Plan& plan);
Plan parsePlan(const std::string& json_text, const std::string& path);
Plan loadPlan(const std::string& path);
void savePlan(const Plan& plan, const std::string& path);

class Scene;
/// Digest of what a plan depends on in a scene: the robot, gripper, every body (shape, pose,
/// role), the held part and the robot's state. A plan made in another world is stale.
std::string sceneFingerprint(const Scene& scene);

struct Task;
/// Digest of a task's content (its canonical JSON: formatting and key order do not count).
std::string taskFingerprint(const Task& task);

/// The digest an approval is bound to: the plan's content (its JSON without the timings),
/// which holds the scene and task fingerprints.
std::string planDigest(const Plan& plan);

}  // namespace handey
