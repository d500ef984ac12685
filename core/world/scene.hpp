#pragma once
// The world model: named bodies with roles and poses, named frames, the robot, gripper and
// range-finder descriptions of the workcell, and the affix/unfix bookkeeping of a held part.

#include <Eigen/Core>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/common/pose.hpp"
#include "core/geometry/polyhedron.hpp"
#include "core/world/sensed.hpp"

namespace handey {

/// obstacle: modelled and known to the planner; part: modelled, can be grasped and moved;
/// clutter: present in the world (the range finder sees it) but unknown to the planner.
enum class BodyRole { Obstacle, Part, Clutter };

const char* toString(BodyRole role);
/// Parses "obstacle" | "part" | "clutter"; std::nullopt for anything else.
std::optional<BodyRole> bodyRoleFromString(const std::string& text);

/// A body's geometry as written in the scene file.
struct Shape {
  enum class Kind { Mesh, Box };
  Kind kind = Kind::Box;
  std::string mesh;           ///< path as written (relative to the scene file), Kind::Mesh
  std::string mesh_resolved;  ///< absolute path of the mesh file, Kind::Mesh
  double scale = 1.0;         ///< Kind::Mesh
  Eigen::Vector3d box = Eigen::Vector3d::Zero();  ///< full size, Kind::Box (centred box)
};

struct Body {
  std::string name;
  BodyRole role = BodyRole::Obstacle;
  Shape shape;
  Pose pose = Pose::Identity();          ///< body frame in the world
  std::optional<Eigen::Vector3d> color;  ///< RGB in [0, 1], display only
  PolyhedronPtr geometry;                ///< in the body frame; set by the loader
};

/// Axis-aligned box in the world frame, as a scene file gives it ("min", "max"). Not
/// Eigen::AlignedBox3d, which the code uses to gather bounds: that one starts empty (min above
/// max, at the extremes of double) where this one starts as the zero box, so a Scene made in
/// code whose areas are not set would save other numbers (and fail the min <= max check on
/// reading) if the two were one type.
struct AxisBox {
  Eigen::Vector3d min = Eigen::Vector3d::Zero();
  Eigen::Vector3d max = Eigen::Vector3d::Zero();
  bool contains(const Eigen::Vector3d& p) const {
    return (p.array() >= min.array()).all() && (p.array() <= max.array()).all();
  }
  Eigen::Vector3d center() const { return 0.5 * (min + max); }
  Eigen::Vector3d size() const { return max - min; }
};

struct RobotSpec {
  std::string urdf;                             ///< as written
  std::string urdf_resolved;                    ///< absolute
  std::map<std::string, std::string> packages;  ///< package name -> folder (absolute after load)
  Pose base_pose = Pose::Identity();
  std::string tool_link;
  std::vector<double> home;
  std::string srdf;           ///< optional, as written
  std::string srdf_resolved;  ///< optional, absolute
};

/// The parallel-jaw gripper, in its own frame G mounted at `mount_pose` on the tool link.
/// Convention: z of G is the approach direction (out of the flange), the jaws close along y.
/// Stacked along +z from the flange: force sensor [0, fs_z], cross-piece [fs_z, fs_z + cp_z],
/// fingers [fs_z + cp_z, fs_z + cp_z + f_z]; each box is centred on the z axis in x, the
/// fingers' inner faces are at y = +-opening/2. The grip point is on the z axis at
/// `grip_depth` above the finger tips.
struct GripperSpec {
  Pose mount_pose = Pose::Identity();
  double opening_min = 0.0;
  double opening_max = 0.08;
  Eigen::Vector3d finger = Eigen::Vector3d(0.02, 0.01, 0.05);
  Eigen::Vector3d cross_piece = Eigen::Vector3d(0.03, 0.12, 0.02);
  Eigen::Vector3d force_sensor = Eigen::Vector3d(0.06, 0.06, 0.03);
  double grip_depth = 0.025;  ///< scene files: half the finger length when not given
};

/// The laser range finder: a pinhole depth camera. `pose` is the optical frame in the world
/// (z along the view direction, x to the right of the image, y down).
struct RangeFinderSpec {
  Pose pose = Pose::Identity();
  int width = 640;
  int height = 480;
  double fx = 525.0, fy = 525.0, cx = 319.5, cy = 239.5;  // pixels
  double min_range = 0.3;
  double max_range = 3.0;
  double noise_sigma = 0.0;
};

/// A named frame fixed to the world or to a body.
struct NamedFrame {
  std::string name;
  std::string parent = "world";  ///< "world" or a body name
  Pose pose = Pose::Identity();  ///< in the parent's frame
};

/// The current state of the arm and gripper, as saved with the scene.
struct RobotState {
  std::vector<double> q;        ///< empty: at home
  double gripper_opening = -1;  ///< negative: fully open
  /// False when an execution lost the link to the controller: q and the opening are the last
  /// it reported, not where the arm is. Planning from such a scene is refused until the state
  /// is read from the controller again. Saved as "known": false.
  bool known = true;
};

class Scene {
 public:
  std::string name;
  std::string source;    ///< path of the scene file it was loaded from ("" if built in code)
  std::string base_dir;  ///< folder that relative paths resolve against
  RobotSpec robot;
  GripperSpec gripper;
  RangeFinderSpec range_finder;
  AxisBox v_area;
  AxisBox regrasp_area;
  RobotState state;
  /// What the range finder saw that no model explains (built by buildOccupancy from a depth
  /// map): obstacles for every collision world made from this scene. Not saved with it.
  SensedOccupancy sensed;

  const std::vector<Body>& bodies() const { return bodies_; }
  const std::vector<NamedFrame>& frames() const { return frames_; }

  /// Adds a body; throws InputError if the name is empty or taken (by a body or a frame) or
  /// the pose is not finite. Builds `geometry` when it is empty (the box, or the mesh loaded).
  /// The reference is valid until the next addBody/removeBody.
  Body& addBody(Body body);
  /// Adds a named frame; throws InputError if the name is taken or the parent is unknown
  /// (the parent may be "world", a body or an earlier frame).
  void addFrame(NamedFrame frame);
  /// Removes a body, the frames hanging on it, and the grasp if it was held.
  void removeBody(const std::string& name);

  const Body* findBody(const std::string& name) const;
  const NamedFrame* findFrame(const std::string& name) const;
  /// Throws InputError("", "body", "unknown body 'NAME'") when absent.
  const Body& body(const std::string& name) const;

  /// Assigns a location (world frame) to a body. An affixed body cannot be moved this way.
  void setPose(const std::string& body_name, const Pose& pose_world);
  /// World pose of "world", a body or a named frame.
  Pose poseOf(const std::string& frame) const;
  /// Expresses a world pose in another frame ("world", a body or a named frame).
  Pose express(const Pose& pose_world, const std::string& frame) const;

  /// The world pose of the robot's tool link (the frame the gripper is mounted on); moving
  /// it carries the held part along, so poses "in the tool frame" are in the tool link frame.
  const Pose& toolPose() const { return tool_pose_; }
  void setToolPose(const Pose& tool_world);
  /// Affixes a part to the gripper: from now on its pose follows the tool. Throws InputError
  /// for a body that is not a part, or while another part is held.
  void affix(const std::string& part);
  /// Affixes a part with a known pose in the tool frame, keeping the part where it is: the
  /// tool pose is set to match (restoring a saved state, where the arm's FK is not known here).
  void affixAt(const std::string& part, const Pose& part_in_tool);
  /// Releases the held part where it is.
  void unfix(const std::string& part);
  const std::optional<std::string>& held() const { return held_; }
  /// Pose of the held part in the tool frame (valid while held()).
  const Pose& heldInTool() const { return held_in_tool_; }

  /// Resolves a path written in the scene file (relative to base_dir) to an absolute one.
  std::string resolvePath(const std::string& path) const;

 private:
  Body& mutableBody(const std::string& name);
  /// "world", a body or a frame.
  bool nameTaken(const std::string& name) const;
  const Body& affixable(const std::string& part) const;

  std::vector<Body> bodies_;
  std::vector<NamedFrame> frames_;
  Pose tool_pose_ = Pose::Identity();
  std::optional<std::string> held_;
  Pose held_in_tool_ = Pose::Identity();
};

/// Compares two scenes field by field (poses within `tolerance`); on difference returns
/// false and, if `why` is given, says what differs.
bool approxEqual(const Scene& a, const Scene& b, double tolerance = 1e-9,
                 std::string* why = nullptr);

/// Throws InputError(scene.source, "state.known", ...) when the scene's robot state is unknown
/// (an execution lost the link): nothing is planned from it until it is read again.
void requireKnownRobotState(const Scene& scene);

/// The scene with every clutter body an obstacle: the world as solid as it really is, for
/// what must not pass through the clutter the planner does not model (a controller's contact
/// stops, the re-check of a plan against the truth). The clutter bodies move to the end.
Scene withClutterAsObstacles(const Scene& scene);

}  // namespace handey
