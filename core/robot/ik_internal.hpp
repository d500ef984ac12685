#pragma once
// Private to the inverse-kinematics sources: the arm as a product of exponentials (joint axes
// at q = 0), the algorithms behind IkSolver, and the helpers they share.

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>

#include "core/robot/ik.hpp"

namespace handey {
namespace ik_detail {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

/// One revolute joint as a screw: unit axis direction and a point on the axis, both in the
/// arm's base frame at q = 0.
struct Axis {
  Eigen::Vector3d w = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  double lower = -M_PI;
  double upper = M_PI;
};

/// The arm in product-of-exponentials form: tool(q) = base * E1(q1) ... E6(q6) * home, where
/// Ei rotates about axis i. It is the ArmModel's chain (origin_i * Rot(axis_i, q_i) ...)
/// rewritten, so both give the same poses.
struct Chain {
  std::array<Axis, 6> axes;
  Pose home = Pose::Identity();  ///< tool link in the base frame at q = 0
  Pose base = Pose::Identity();
  Pose base_inv = Pose::Identity();

  /// Throws InputError naming the file when the arm does not have six joints.
  static Chain fromArm(const ArmModel& arm);

  /// Tool pose in the base frame (without the base pose).
  Pose forward(const IkJoints& q) const;
  /// Tool pose in the base frame and the geometric Jacobian there (linear rows first) of the
  /// tool origin.
  void forwardJacobian(const IkJoints& q, Pose& tool, Matrix6d& jacobian) const;
};

constexpr double kTwoPi = 2.0 * M_PI;

/// Angle in [-pi, pi] (std::remainder is exact but too slow for the closed-form hot path).
inline double wrapAngle(double a) {
  if (a >= -M_PI && a <= M_PI) return a;
  return a - kTwoPi * std::floor(a / kTwoPi + 0.5);
}

/// Position and orientation error (base frame) that moves `current` onto `target`.
Vector6d poseErrorVector(const Pose& target, const Pose& current);
/// max(position error in m, rotation angle in rad).
double poseResidual(const Pose& target, const Pose& current);

/// Damped least squares (Levenberg-Marquardt) from q towards `target` (base frame), starting
/// with damping `lambda` (small when q is already close). Returns the final residual; q is
/// updated in place, its angles wrapped into [-pi, pi].
double refine(const Chain& chain, const Pose& target, IkJoints& q, int max_iterations,
              double tolerance, double lambda = 1e-3);

/// Appends every copy of q (angles taken modulo 2 pi) that lies inside the joint limits.
void appendWithinLimits(const Chain& chain, const IkJoints& q, std::uint8_t flags,
                        IkSolutions& out);

/// Sets status and reason after the branches were appended: Ok, or `none_reason` with
/// `status_if_none` when no branch was found, or OutsideLimits when branches exist but none
/// inside the limits.
void finish(IkSolutions& out, int branches, IkSolutions::Status status_if_none,
            const char* none_reason);

}  // namespace ik_detail

/// An algorithm behind IkSolver. solve() receives the target in the base frame, an optional
/// seed (nullptr: none) and an out value already cleared.
struct IkSolver::Impl {
  virtual ~Impl() = default;
  virtual void solve(const Pose& target_base, const IkJoints* seed, IkSolutions& out) const = 0;

  ArmModelPtr arm;
  ik_detail::Chain chain;
  IkKind kind = IkKind::Numeric;
  std::string kind_name;
  std::string description;
};

namespace ik_detail {

/// The closed-form solver for the arm, or nullptr with `why` set when its geometry has none.
std::unique_ptr<IkSolver::Impl> makeClosedForm(const Chain& chain, std::string& why);
std::unique_ptr<IkSolver::Impl> makeNumeric(const Chain& chain, const IkOptions& options);

}  // namespace ik_detail
}  // namespace handey
