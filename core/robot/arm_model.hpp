#pragma once
// An immutable serial-arm model read from URDF (urdfdom): the chain of joints from the root
// link to the tool link, joint limits, and the geometry of every link. Shared between
// threads as std::shared_ptr<const ArmModel>; algorithms (FK, Jacobian, IK) are free of
// hidden state so each planner thread only owns its joint vectors.

#include <Eigen/Core>
#include <cmath>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/common/pose.hpp"
#include "core/geometry/polyhedron.hpp"

namespace handey {

/// One geometric element of a link, in the link frame.
struct LinkGeometry {
  PolyhedronPtr shape;  ///< already scaled
  Pose origin = Pose::Identity();
  Eigen::Vector3d color = Eigen::Vector3d(0.7, 0.7, 0.7);
};

struct Link {
  std::string name;
  std::vector<LinkGeometry> visual;
  /// Collision geometry; the visual geometry when the URDF has none (with a warning).
  std::vector<LinkGeometry> collision;
  /// The URDF links merged into this one (this link first, then its fixed children).
  std::vector<std::string> urdf_links;
};

/// A joint of the tool chain. Fixed joints are folded into the next joint's origin, so every
/// entry here is a moving (revolute) joint.
struct Joint {
  std::string name;
  std::string child_link;          ///< the link this joint moves
  Pose origin = Pose::Identity();  ///< from the previous moving frame to this joint
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  ///< in the joint frame, unit
  /// Joint limits. A continuous joint gets [-2 pi, 2 pi] (the range of the UR controllers), so
  /// a planner can turn it either way from any start without a jump at +-pi.
  double lower = -M_PI;
  double upper = M_PI;
  double max_velocity = 1.0;  ///< rad/s (URDF value, or 1.0 when it gives none)
  bool continuous = false;    ///< URDF type "continuous": angles that differ by 2 pi coincide
};

struct UrdfOptions {
  /// package name -> folder, for package:// URIs.
  std::map<std::string, std::string> packages;
  /// Folders searched for "package://NAME/..." when NAME is not in `packages`: the package
  /// is taken to be the folder NAME inside one of them.
  std::vector<std::string> package_search_path;
  /// Empty: the leaf reached through the most moving joints (ties: fewer fixed joints, then
  /// the first name alphabetically).
  std::string tool_link;
  Pose base_pose = Pose::Identity();
  std::string srdf;  ///< optional: disabled self-collision pairs
  /// false: mesh files are not read (links keep only their primitive shapes). For users that
  /// need kinematics only (fk, ik); saves the time of loading big meshes.
  bool load_meshes = true;
};

class ArmModel {
 public:
  /// Reads a URDF. Throws InputError naming the file (and link or joint) when it does not
  /// parse, a mesh is missing, a package is unknown, the tool link is unknown, or the chain
  /// to the tool link holds a joint other than revolute, continuous or fixed. Not fatal, in
  /// warnings(): a missing visual mesh of a link that has collision geometry (the collision
  /// geometry is shown instead), links with no <collision> (their visual geometry collides),
  /// mimic relations (ignored), links behind moving joints off the tool chain (left out).
  static std::shared_ptr<const ArmModel> loadUrdf(const std::string& path,
                                                  const UrdfOptions& options = {});

  const std::string& name() const { return name_; }
  const std::string& source() const { return source_; }
  int dof() const { return static_cast<int>(joints_.size()); }
  const std::vector<Joint>& joints() const { return joints_; }
  /// Links attached to the chain: links_[0] the root (and anything fixed to it), then the
  /// link moved by each joint (fixed children merged into it, their geometry re-expressed).
  /// The link that joint i moves is links()[i + 1].
  const std::vector<Link>& links() const { return links_; }
  /// Index in links() of the link that holds a URDF link (merged ones included), or -1.
  int linkIndex(const std::string& urdf_link) const;
  /// Index in joints() of a joint by name, or -1.
  int jointIndex(const std::string& joint_name) const;
  const std::string& toolLink() const { return tool_link_; }
  /// Tool link frame in the last moving link's frame.
  const Pose& toolOffset() const { return tool_offset_; }
  const Pose& basePose() const { return base_pose_; }
  /// Pairs of link names whose collisions are never checked (adjacent links, SRDF pairs).
  const std::vector<std::pair<std::string, std::string>>& disabledPairs() const {
    return disabled_pairs_;
  }
  /// Warnings raised while loading (mimic joints ignored, visual used as collision, ...).
  const std::vector<std::string>& warnings() const { return warnings_; }

  Eigen::VectorXd lowerLimits() const;
  Eigen::VectorXd upperLimits() const;
  /// True when q has dof() finite entries inside the joint limits (false, never a throw, for a
  /// vector of the wrong size or with NaN).
  bool withinLimits(const Eigen::VectorXd& q, double tolerance = 1e-12) const;

  // The kinematics below throw InputError (field "q") when q does not have dof() finite
  // entries; they do not check the limits.

  /// World poses of every link in links() at configuration q (size links().size()).
  std::vector<Pose> linkPoses(const Eigen::VectorXd& q) const;
  /// Same, into a caller-owned vector (no allocation once it has the right size).
  void linkPoses(const Eigen::VectorXd& q, std::vector<Pose>& poses) const;
  /// World pose of the tool link. Allocation-free.
  Pose toolPose(const Eigen::VectorXd& q) const;
  /// Geometric Jacobian (6 x dof, linear rows first) of the tool link origin, world frame:
  /// [v; w] = J qdot.
  Eigen::MatrixXd jacobian(const Eigen::VectorXd& q) const;

 private:
  std::string name_;
  std::string source_;
  std::vector<Joint> joints_;
  std::vector<Link> links_;
  std::string tool_link_;
  Pose tool_offset_ = Pose::Identity();
  Pose base_pose_ = Pose::Identity();
  std::vector<std::pair<std::string, std::string>> disabled_pairs_;
  std::vector<std::string> warnings_;

  // Joint origins split for the FK inner loop; axes along +-x, +-y, +-z (the usual case) take
  // a cheaper rotation than a general axis.
  struct JointKinematics {
    Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
    Eigen::Vector3d translation = Eigen::Vector3d::Zero();
    Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
    bool identity_rotation = true;
    int axis_index = 2;  ///< 0, 1, 2 for an axis along x, y, z; -1 for a general axis
    double axis_sign = 1.0;
  };
  std::vector<JointKinematics> kinematics_;
  std::map<std::string, int> link_index_;

  void checkQ(const Eigen::VectorXd& q) const;
  // Walks the chain; writes the world frame of links()[i + 1] into frames[i] when frames is
  // not null. Returns the last moving link's world rotation and position in r and p.
  void walk(const double* q, Eigen::Matrix3d& r, Eigen::Vector3d& p, Pose* frames) const;
  void finishSetup();  // kinematics_, link_index_ from joints_ and links_
};

using ArmModelPtr = std::shared_ptr<const ArmModel>;

/// XML elements nested deeper than this in a URDF or an SRDF are refused before the file is
/// parsed (TinyXML parses recursively: a deep file would overflow the stack).
inline constexpr int kMaxXmlDepth = 100;

/// Throws InputError(path, "line N", ...) when elements of `text` are nested deeper than
/// `max_depth`; comments, CDATA, declarations and quoted attribute values do not count.
void checkXmlDepth(const std::string& path, const std::string& text, int max_depth);

}  // namespace handey
