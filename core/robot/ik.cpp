#include "core/robot/ik.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "core/common/error.hpp"
#include "core/robot/ik_internal.hpp"

namespace handey {

const char* toString(IkKind kind) {
  switch (kind) {
    case IkKind::SphericalWrist:
      return "closed-form-spherical-wrist";
    case IkKind::UrType:
      return "closed-form-ur";
    case IkKind::Numeric:
      return "numeric";
  }
  return "numeric";
}

const char* toString(IkSolutions::Status status) {
  switch (status) {
    case IkSolutions::Status::Ok:
      return "ok";
    case IkSolutions::Status::Unreachable:
      return "unreachable";
    case IkSolutions::Status::OutsideLimits:
      return "outside-limits";
    case IkSolutions::Status::NotFound:
      return "not-found";
  }
  return "unreachable";
}

namespace ik_detail {

Chain Chain::fromArm(const ArmModel& arm) {
  if (arm.dof() != 6) {
    throw InputError(arm.source(), "joints",
                     "inverse kinematics needs a chain of six revolute joints; the chain to '" +
                         arm.toolLink() + "' has " + std::to_string(arm.dof()));
  }
  Chain chain;
  Pose frame = Pose::Identity();
  for (int i = 0; i < 6; ++i) {
    const Joint& joint = arm.joints()[static_cast<size_t>(i)];
    frame = frame * joint.origin;
    Axis& axis = chain.axes[static_cast<size_t>(i)];
    axis.w = (frame.linear() * joint.axis).normalized();
    axis.p = frame.translation();
    axis.lower = joint.lower;
    axis.upper = joint.upper;
    if (!(axis.lower <= axis.upper)) {
      throw InputError(arm.source(), "joint '" + joint.name + "' limit",
                       "lower limit " + std::to_string(joint.lower) + " is above upper limit " +
                           std::to_string(joint.upper));
    }
  }
  chain.home = frame * arm.toolOffset();
  chain.base = arm.basePose();
  chain.base_inv = chain.base.inverse();
  return chain;
}

Pose Chain::forward(const IkJoints& q) const {
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  for (int i = 0; i < 6; ++i) {
    const Axis& a = axes[static_cast<size_t>(i)];
    const Eigen::Matrix3d ri = Eigen::AngleAxisd(q[i], a.w).toRotationMatrix();
    // (r, t) * (ri, p - ri p): rotation about the axis through p.
    t += r * (a.p - ri * a.p);
    r = r * ri;
  }
  Pose out;
  out.linear() = r * home.linear();
  out.translation() = r * home.translation() + t;
  out.makeAffine();
  return out;
}

void Chain::forwardJacobian(const IkJoints& q, Pose& tool, Matrix6d& jacobian) const {
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  std::array<Eigen::Vector3d, 6> w, p;
  for (int i = 0; i < 6; ++i) {
    const Axis& a = axes[static_cast<size_t>(i)];
    w[static_cast<size_t>(i)] = r * a.w;
    p[static_cast<size_t>(i)] = r * a.p + t;
    const Eigen::Matrix3d ri = Eigen::AngleAxisd(q[i], a.w).toRotationMatrix();
    t += r * (a.p - ri * a.p);
    r = r * ri;
  }
  tool.linear() = r * home.linear();
  tool.translation() = r * home.translation() + t;
  tool.makeAffine();
  for (int i = 0; i < 6; ++i) {
    const auto k = static_cast<size_t>(i);
    jacobian.block<3, 1>(0, i) = w[k].cross(tool.translation() - p[k]);
    jacobian.block<3, 1>(3, i) = w[k];
  }
}

Vector6d poseErrorVector(const Pose& target, const Pose& current) {
  Vector6d e;
  e.head<3>() = target.translation() - current.translation();
  const Eigen::AngleAxisd rot(target.linear() * current.linear().transpose());
  e.tail<3>() = rot.angle() * rot.axis();
  return e;
}

double poseResidual(const Pose& target, const Pose& current) {
  const double dp = (target.translation() - current.translation()).norm();
  const double dr = Eigen::AngleAxisd(target.linear() * current.linear().transpose()).angle();
  return std::max(dp, dr);
}

double refine(const Chain& chain, const Pose& target, IkJoints& q, int max_iterations,
              double tolerance, double lambda) {
  Pose current;
  Matrix6d jac;
  chain.forwardJacobian(q, current, jac);
  Vector6d err = poseErrorVector(target, current);
  double cost = err.squaredNorm();
  Pose trial_pose;
  Matrix6d trial_jac;
  for (int it = 0; it < max_iterations; ++it) {
    if (std::max(err.head<3>().norm(), err.tail<3>().norm()) < tolerance) break;
    const Matrix6d normal = jac.transpose() * jac + lambda * Matrix6d::Identity();
    const Vector6d step = normal.ldlt().solve(jac.transpose() * err);
    const IkJoints trial = q + step;
    chain.forwardJacobian(trial, trial_pose, trial_jac);
    const Vector6d trial_err = poseErrorVector(target, trial_pose);
    const double trial_cost = trial_err.squaredNorm();
    if (trial_cost < cost) {
      q = trial;
      jac = trial_jac;
      err = trial_err;
      cost = trial_cost;
      lambda = std::max(lambda * 0.1, 1e-14);
    } else {
      lambda *= 10.0;
      if (lambda > 1e4) break;  // stuck in a local minimum
    }
  }
  for (int i = 0; i < 6; ++i) q[i] = wrapAngle(q[i]);
  return std::max(err.head<3>().norm(), err.tail<3>().norm());
}

namespace {

// Copies of an angle inside a joint's range: q + 2 k pi. A range wider than this many turns
// is taken as unlimited (continuous joints), so only the angle in [-pi, pi] is kept.
constexpr int kMaxCopies = 6;
// An angle this close outside a limit is clamped onto it (round-off of the closed form).
constexpr double kLimitTolerance = 1e-10;

int copiesWithinLimits(double angle, const Axis& axis, double* copies) {
  if (axis.upper - axis.lower > (kMaxCopies - 1) * kTwoPi) {
    copies[0] = angle;
    return 1;
  }
  int n = 0;
  const double first = std::ceil((axis.lower - kLimitTolerance - angle) / kTwoPi);
  for (double k = first; n < kMaxCopies; k += 1.0) {
    const double value = angle + k * kTwoPi;
    if (value > axis.upper + kLimitTolerance) break;
    copies[n++] = std::clamp(value, axis.lower, axis.upper);
  }
  return n;
}

}  // namespace

void appendWithinLimits(const Chain& chain, const IkJoints& q, std::uint8_t flags,
                        IkSolutions& out) {
  double copies[6][kMaxCopies];
  int count[6];
  for (int j = 0; j < 6; ++j) {
    count[j] = copiesWithinLimits(wrapAngle(q[j]), chain.axes[static_cast<size_t>(j)], copies[j]);
    if (count[j] == 0) return;
  }
  int index[6] = {0, 0, 0, 0, 0, 0};
  while (true) {
    IkJoints s;
    for (int j = 0; j < 6; ++j) s[j] = copies[j][index[j]];
    out.solutions.push_back(s);
    out.singularity.push_back(flags);
    int j = 5;
    while (j >= 0 && ++index[j] == count[j]) index[j--] = 0;
    if (j < 0) break;
  }
}

void finish(IkSolutions& out, int branches, IkSolutions::Status status_if_none,
            const char* none_reason) {
  if (!out.solutions.empty()) {
    out.status = IkSolutions::Status::Ok;
    out.reason.clear();
  } else if (branches > 0) {
    out.status = IkSolutions::Status::OutsideLimits;
    out.reason = "every configuration reaching the pose is outside the joint limits";
  } else {
    out.status = status_if_none;
    out.reason = none_reason;
  }
}

}  // namespace ik_detail

IkSolver::IkSolver(std::unique_ptr<const Impl> impl) : impl_(std::move(impl)) {}
IkSolver::~IkSolver() = default;

std::shared_ptr<const IkSolver> IkSolver::create(ArmModelPtr arm, const IkOptions& options) {
  if (!arm) throw InputError("", "arm", "no arm model given to the IK solver");
  const ik_detail::Chain chain = ik_detail::Chain::fromArm(*arm);
  std::unique_ptr<Impl> impl;
  std::string why;
  if (options.method != IkOptions::Method::Numeric) {
    impl = ik_detail::makeClosedForm(chain, why);
    if (!impl && options.method == IkOptions::Method::ClosedForm) {
      throw InputError(arm->source(), "ik", "no closed-form inverse kinematics: " + why);
    }
  }
  if (!impl) {
    if (options.restarts < 1 || options.max_iterations < 1) {
      throw InputError("", "ik options", "restarts and max_iterations must be at least 1");
    }
    impl = ik_detail::makeNumeric(chain, options);
    if (!why.empty()) impl->description += "; no closed form: " + why;
  }
  impl->arm = std::move(arm);
  impl->kind_name = toString(impl->kind);
  return std::shared_ptr<const IkSolver>(new IkSolver(std::move(impl)));
}

std::string IkSolver::closedFormObstacle(const ArmModel& arm) {
  if (arm.dof() != 6) {
    return "the chain has " + std::to_string(arm.dof()) + " joints, not six";
  }
  std::string why;
  const auto impl = ik_detail::makeClosedForm(ik_detail::Chain::fromArm(arm), why);
  return impl ? std::string() : why;
}

IkKind IkSolver::kind() const { return impl_->kind; }
const std::string& IkSolver::kindName() const { return impl_->kind_name; }
const std::string& IkSolver::description() const { return impl_->description; }
const ArmModelPtr& IkSolver::arm() const { return impl_->arm; }

IkSolutions IkSolver::solve(const Pose& tool_world) const {
  IkSolutions out;
  solve(tool_world, out);
  return out;
}

namespace {

void checkPose(const Pose& pose) {
  if (!isFinite(pose)) throw InputError("", "pose", "the target pose is not finite (NaN or inf)");
  const Eigen::Matrix3d r = pose.linear();
  const double off = (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (off > 1e-9 || r.determinant() < 0.0) {
    throw InputError(
        "", "pose",
        "the target rotation is not a rotation matrix (deviation " + std::to_string(off) + ")");
  }
}

void reset(IkSolutions& out, IkKind kind) {
  out.status = IkSolutions::Status::Unreachable;
  out.solutions.clear();
  out.singularity.clear();
  out.singular = false;
  out.solver = kind;
  out.reason.clear();
}

void summarize(IkSolutions& out) {
  out.singular = std::any_of(out.singularity.begin(), out.singularity.end(),
                             [](std::uint8_t f) { return f != kIkRegular; });
}

}  // namespace

void IkSolver::solve(const Pose& tool_world, IkSolutions& out) const {
  checkPose(tool_world);
  reset(out, impl_->kind);
  impl_->solve(impl_->chain.base_inv * tool_world, nullptr, out);
  summarize(out);
}

void IkSolver::solve(const Pose& tool_world, const Eigen::VectorXd& seed, IkSolutions& out) const {
  checkPose(tool_world);
  if (seed.size() != 6 || !seed.allFinite()) {
    throw InputError("", "seed",
                     "the seed configuration needs six finite joint angles, got " +
                         std::to_string(seed.size()) + " entries");
  }
  reset(out, impl_->kind);
  const IkJoints s = seed;
  impl_->solve(impl_->chain.base_inv * tool_world, &s, out);
  summarize(out);
}

}  // namespace handey
