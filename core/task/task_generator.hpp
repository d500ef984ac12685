#pragma once
// Generated tasks for benchmarking the interpreter on cases it was not tuned on: each task is a
// workcell built in memory (one of three arms, a table, a range finder above the V-area), a
// part A made at random (boxes, extruded profiles, L, U, T and stepped profiles, prisms), a
// fixture B (a plate, a wall, a slot, a step, a square hole), clutter near A, along the way and
// near the goal, and the relations that say where A goes; with what the outcome should be
// (solvable, or refused at a known stage for a known reason). The generator knows the truth, so
// a plan can be re-checked against it independently of the planner's own bookkeeping.
//
// Task i of seed S depends on (S, i) only, never on how many tasks are asked for.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/task/task.hpp"
#include "core/world/scene.hpp"

namespace handey {

/// The arms a generated workcell can have: the bundled PUMA and, from the external data, the
/// UR5 and the ABB IRB 120.
inline const std::vector<std::string>& generatorArmNames() {
  static const std::vector<std::string> names = {"puma", "ur5", "abb"};
  return names;
}

/// How far (m) a motion of a part may move its surface and still give the same solid for the
/// truth: the re-check of a plan accepts a final pose through such a near-symmetry (what the
/// range finder cannot tell: the second look's 3 mm depth tolerance), so the generator builds
/// no task that needs a regrasp which one of them avoids.
constexpr double kSameSolidTolerance = 0.003;

struct TaskGeneratorOptions {
  int count = 20;                                       ///< how many tasks (1..10000): --generate
  long long seed = 1;                                   ///< >= 0: --seed
  std::vector<std::string> arms = generatorArmNames();  ///< subset of generatorArmNames: --arms
  /// Where the bundled models are (the PUMA's URDF) and the external data (the UR5 and the
  /// ABB); relative to the working folder unless absolute.
  std::string models_dir = "models";
  std::string shared_data_dir = "../shared/data";
};

/// What the interpreter should make of a generated task.
struct ExpectedOutcome {
  bool solvable = true;
  /// Unsolvable: the stage the plan should fail at (Plan::failed_stage) and a word its reason
  /// should contain.
  std::string stage;
  std::string keyword;
  /// Solvable: the regrasps of the generator's witness (0: a grasp works at both ends, 1 or
  /// 2: none does, and the witness puts the part down that many times; see WitnessGrasp). The
  /// planner's grasps are not the generator's: it may do with fewer, or regrasp differently.
  /// Never -1 any more (it was "a regrasp is needed; whether one can be done is unknown").
  int regrasps = 0;
};

/// One put-down and pick-up of a regrasp witness: the part resting in the regrasp area on one
/// of its stable placements, and the two grasps that put it down there and pick it up again,
/// each checked by IK and the collision model in one arm configuration with the gripper open
/// (the part resting there, the fingertips 2 mm above the table, 5 cm back along the approach
/// free) and closed on the part (the arm, the gripper and the held part touching nothing but
/// the table the part rests on). Gripper frames G in the world.
struct WitnessRegrasp {
  /// Where the part rests: resting on the table top at the regrasp area's spot (regraspSpot,
  /// where the planner puts parts down), inside the area.
  Pose part_world = Pose::Identity();
  int placement = -1;  ///< index in computePlacements(part)
  double phi = 0.0;    ///< the placement's turn about the vertical (rad), see placementPose
  Pose put_down = Pose::Identity();
  Pose pick_up = Pose::Identity();
  double put_down_width = 0.0;  ///< between the faces under the jaws (m)
  double pick_up_width = 0.0;
};

/// A grasp the generator checked (by IK and the collision model, against the truth with each
/// clutter box as the range finder will show it) that picks a part up where it starts, or holds
/// it at its goal: the witness that the task can be done. Gripper frames G in the world. When
/// no single grasp does both, the regrasps that join them: the grasp at the start, in the
/// part's frame, is the first put-down's, each pick-up is the next put-down's (or, the last,
/// the grasp at the goal).
struct WitnessGrasp {
  std::string part;
  std::optional<Pose> at_start;
  std::optional<Pose> at_goal;
  double width = 0.0;       ///< between the faces under the jaws at the start (m)
  double goal_width = 0.0;  ///< ... at the goal
  bool same = false;        ///< one grasp does both (no regrasp needed)
  /// Not same (a solvable task): one or two put-downs, in order.
  std::vector<WitnessRegrasp> regrasps;
};

struct GeneratedTask {
  int index = 0;
  std::uint64_t seed = 0;  ///< of this task alone (taskSeed), also the seed to plan it with
  std::string name;        ///< e.g. "g1_0007_ur5_slot"
  std::string arm;         ///< one of generatorArmNames()
  /// Labels for the per-category report: "arm:ur5", "part:L", "fixture:slot", "start:lying",
  /// "clutter:path", "regrasp", "two_step", "unsolvable:reach"...
  std::vector<std::string> categories;
  ExpectedOutcome expected;
  /// The truth: every part where it really is, clutter (role clutter) included.
  Scene scene;
  Task task;
  std::vector<std::string> clutter;  ///< names of the clutter bodies
  /// Bodies whose geometry the generator made (the parts, the fixture): writeGeneratedTask
  /// writes them as STL beside the scene.
  std::vector<std::string> generated_meshes;
  /// Per part: the grasps that show the task can be done (or, at the goal of a blocked one,
  /// that none was found).
  std::vector<WitnessGrasp> witnesses;
  /// What was built, in words (sizes, clearances), for the report.
  std::string description;

  bool hasCategory(const std::string& category) const;
};

/// Makes generated tasks. Loads the arms once; generate() is const and deterministic.
class TaskGenerator {
 public:
  /// Validates the options: count 1..10000 (InputError field "--generate"), seed >= 0
  /// ("--seed"), arms known and not empty ("--arms"), and the arms' files present (the PUMA's
  /// under models_dir: "--models"; the UR5's and the ABB's under shared_data_dir:
  /// "--shared-data", naming the arm and the file).
  explicit TaskGenerator(const TaskGeneratorOptions& options);
  ~TaskGenerator();
  TaskGenerator(const TaskGenerator&) = delete;
  TaskGenerator& operator=(const TaskGenerator&) = delete;

  const TaskGeneratorOptions& options() const;
  /// Task `index` (0 <= index < count). Throws InputError for an index out of range.
  GeneratedTask generate(int index) const;

  /// The seed of task `index` of generator seed `seed` (below 2^31, so that `handey-cli plan
  /// --seed` takes it exactly).
  static std::uint64_t taskSeed(long long seed, int index);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The world a plan is re-checked against: the truth with every clutter body as the solid
/// obstacle it is.
Scene truthWorld(const GeneratedTask& task);

/// Writes the task's scene (DIR/NAME.scene.json, its generated meshes as DIR/NAME.BODY.stl) and
/// task (DIR/NAME.task.json), so that `handey-cli plan` can reproduce it; returns the two
/// paths. Creates DIR when missing; throws InputError naming DIR when it cannot be written.
std::pair<std::string, std::string> writeGeneratedTask(const GeneratedTask& task,
                                                       const std::string& dir);

/// ASCII STL of a polyhedron's triangles (the exact vertices, 9 significant digits).
void writeStl(const Polyhedron& mesh, const std::string& path, const std::string& solid_name);

}  // namespace handey
