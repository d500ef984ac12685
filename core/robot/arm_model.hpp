#pragma once
// An immutable serial-arm model read from URDF (urdfdom): the chain of joints from the root
// link to the tool link, joint limits, and the geometry of every link. Shared between
// threads as std::shared_ptr<const ArmModel>; algorithms (FK, Jacobian, IK) are free of
// hidden state so each planner thread only owns its joint vectors.

#include <Eigen/Core>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/geometry/polyhedron.hpp"
#include "core/geometry/pose.hpp"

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
};

/// A joint of the tool chain. Fixed joints are folded into the next joint's origin, so every
/// entry here is a moving (revolute) joint.
struct Joint {
  std::string name;
  std::string child_link;        ///< the link this joint moves
  Pose origin = Pose::Identity();  ///< from the previous moving frame to this joint
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  ///< in the joint frame, unit
  double lower = -M_PI;
  double upper = M_PI;
  double max_velocity = 1.0;  ///< rad/s (URDF value, or 1.0 when it gives none)
};

struct UrdfOptions {
  /// package name -> folder, for package:// URIs.
  std::map<std::string, std::string> packages;
  /// Folders searched for "package://NAME/..." when NAME is not in `packages`: the package
  /// is taken to be the folder NAME inside one of them.
  std::vector<std::string> package_search_path;
  std::string tool_link;  ///< empty: the last link of the longest chain
  Pose base_pose = Pose::Identity();
  std::string srdf;  ///< optional: disabled self-collision pairs
};

class ArmModel {
 public:
  /// Reads a URDF. Throws InputError naming the file (and link or joint) when it does not
  /// parse, a mesh is missing, or the tool link is unknown.
  static std::shared_ptr<const ArmModel> loadUrdf(const std::string& path,
                                                  const UrdfOptions& options = {});

  const std::string& name() const { return name_; }
  const std::string& source() const { return source_; }
  int dof() const { return static_cast<int>(joints_.size()); }
  const std::vector<Joint>& joints() const { return joints_; }
  /// Links attached to the chain: links_[0] the root (and anything fixed to it), then the
  /// link moved by each joint (fixed children merged into it, their geometry re-expressed).
  const std::vector<Link>& links() const { return links_; }
  /// Index in links() of the link frame that joint i moves (i + 1).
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

  /// True when q has dof() finite entries inside the joint limits.
  bool withinLimits(const Eigen::VectorXd& q, double tolerance = 1e-12) const;

  /// World poses of every link in links() at configuration q (size links().size()).
  std::vector<Pose> linkPoses(const Eigen::VectorXd& q) const;
  /// World pose of the tool link.
  Pose toolPose(const Eigen::VectorXd& q) const;
  /// Geometric Jacobian (6 x dof, linear rows first) of the tool link origin, world frame.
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
};

using ArmModelPtr = std::shared_ptr<const ArmModel>;

}  // namespace handey
