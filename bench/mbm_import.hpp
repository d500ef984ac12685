#pragma once
// The MotionBenchMaker UR5 problems: MoveIt planning-scene YAML (box and
// cylinder collision objects, an allowed-collision matrix) and motion-plan-request YAML (start
// state, joint goal) read into our world: a Scene with the arm and the obstacles, the start and
// goal joint vectors in the arm's joint order, and the collision options the matrix implies.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/collision/collision_world.hpp"
#include "core/common/pose.hpp"
#include "core/planning/motion_types.hpp"
#include "core/world/scene.hpp"

namespace handey {

/// Where one problem's two files are.
struct MbmProblemRef {
  std::string scenario;      ///< the scenario folder's name, e.g. "table_pick_ur5"
  int index = 0;             ///< NNNN of sceneNNNN.yaml / requestNNNN.yaml
  std::string scene_path;    ///< absolute
  std::string request_path;  ///< absolute
};

/// The folder holding the scenario folders of an mbm_ur5 folder: `dir/problems` when it
/// exists, otherwise `dir/problems.tar.bz2` extracted once (with `tar xjf`, into a temporary
/// folder renamed into place) into a cache folder outside the repository
/// ($XDG_CACHE_HOME/handey, else the system temporary folder), named after the archive's size
/// and modification time so that a new archive is extracted again. Throws InputError naming
/// the folder when it holds neither, or when the extraction fails.
std::string mbmProblemsFolder(const std::string& dir);

/// Every problem of an mbm_ur5 folder (see mbmProblemsFolder), sorted by scenario then index.
/// Throws InputError for a scene without its request (or the reverse) or no problem at all.
std::vector<MbmProblemRef> listMbmProblems(const std::string& dir);

/// One solid primitive of a collision object, as the YAML gives it (world frame).
struct MbmPrimitive {
  enum class Type { Box, Cylinder };
  std::string object;  ///< the collision object's id
  std::string body;    ///< the scene body built from it (the id, or "id/k" for several)
  Type type = Type::Box;
  /// Box: full size. Cylinder: (2 radius, 2 radius, height), the axis along z of `pose`.
  Eigen::Vector3d size = Eigen::Vector3d::Zero();
  Pose pose = Pose::Identity();  ///< object pose x primitive pose
};

struct MbmProblem {
  MbmProblemRef ref;
  /// The arm (ur5.urdf + ur5.srdf, packages resolving to the robot folder, base at the
  /// identity) and one obstacle body per primitive: boxes as Box shapes; cylinders as Mesh
  /// bodies whose geometry is a prism circumscribing the true cylinder (conservative).
  Scene scene;
  std::vector<MbmPrimitive> primitives;
  Eigen::VectorXd start;  ///< in the arm's joint order
  Eigen::VectorXd goal;
  /// with_gripper = false (the Robotiq hand is part of the URDF); disabled_pairs = the
  /// allowed-collision matrix's true entries.
  CollisionWorldOptions options;
  std::vector<std::string> warnings;  ///< fields read but not used (link padding, ...)

  /// start, goal, the YAML's allowed planning time left aside (time_limit_s is the caller's).
  MotionRequest request(double time_limit_s = 1.0) const;
};

/// Sides of the prism that stands for a cylinder.
constexpr int kMbmCylinderSides = 16;

/// Reads a problem. `robot_dir` holds ur5.urdf, ur5.srdf (optional) and the meshes
/// (package://meshes/... resolves to its meshes/ folder). Throws InputError naming the file
/// and the field for malformed YAML, a missing start state or goal, an unknown primitive type,
/// a wrong number of dimensions, a non-finite number, a joint of the arm missing from the
/// start or goal, a goal joint not in the arm, a matrix that is not square.
MbmProblem loadMbmProblem(const MbmProblemRef& ref, const std::string& robot_dir);

/// The problem's collision world. The arm model of a robot folder is loaded once per process
/// and shared by every problem (it is immutable). Building the world still costs about a
/// second: the FCL trees of the link meshes (the Robotiq base and force sensor alone are 84k
/// triangles) are rebuilt for every world; see moveMbmWorld.
CollisionWorld makeMbmWorld(const MbmProblem& problem);

/// Turns `world`, built by makeMbmWorld for `built_for`, into the world of `problem` by moving
/// its bodies (the problems of one scenario differ only in where the obstacles are). Done only
/// when both problems have the same primitives (object, body, type, size, in order) and the
/// same collision options, and no pair of a moving link with a body was left out at
/// construction for touching it at every angle of the first joint (a decision made for the
/// old poses); then the moved world checks every pair a new world would. Returns false and
/// leaves the world as it was otherwise.
bool moveMbmWorld(CollisionWorld& world, const MbmProblem& built_for, const MbmProblem& problem);

}  // namespace handey
