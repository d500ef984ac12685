#pragma once
// Inverse kinematics of six-joint arms, returning every branch inside the joint limits: closed
// form for arms whose joint axes have the spherical-wrist or the UR structure (recognised from
// the geometry of the chain, never from its name), damped least squares with restarts otherwise.

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/common/pose.hpp"
#include "core/robot/arm_model.hpp"

namespace handey {

/// Joint vector of a six-joint arm. Fixed size, so a solution costs no heap allocation;
/// converts implicitly to Eigen::VectorXd.
using IkJoints = Eigen::Matrix<double, 6, 1>;

/// Which algorithm a solver runs.
enum class IkKind {
  SphericalWrist,  ///< closed form: joints 2 and 3 parallel, axes 4, 5, 6 meet in one point
  UrType,          ///< closed form: joints 2, 3, 4 parallel, axes 5 and 6 meet
  Numeric,         ///< damped least squares from seeded restarts; not guaranteed complete
};
/// "closed-form-spherical-wrist", "closed-form-ur" or "numeric".
const char* toString(IkKind kind);

/// Bits of IkSolutions::singularity: the singularity a branch lies at (within about 1e-6 rad
/// or 1e-6 m). At an exact singularity the free angle takes the seed's value (0 without seed),
/// moved into the joint's limits.
enum IkSingularity : std::uint8_t {
  kIkRegular = 0,
  kIkWristSingular = 1,     ///< wrist axes aligned (theta5 = 0 for a spherical wrist)
  kIkShoulderSingular = 2,  ///< wrist centre on (or at the offset of) the first axis
  kIkElbowSingular = 4,     ///< elbow fully stretched or folded
  kIkJacobianSingular = 8,  ///< numeric solver: smallest singular value of the Jacobian < 1e-6
};

/// The answer of IkSolver::solve. Infeasible poses are a normal answer (status and reason).
struct IkSolutions {
  enum class Status {
    Ok,             ///< at least one solution
    Unreachable,    ///< no configuration reaches the pose, joint limits aside
    OutsideLimits,  ///< the pose is reached only by configurations outside the joint limits
    NotFound,       ///< numeric solver: no solution found (which does not prove there is none)
  };
  Status status = Status::Unreachable;
  /// Every branch inside the joint limits (each angle copy q + 2 k pi inside the limits is its
  /// own entry). The closed-form solvers list them in a fixed branch order.
  std::vector<IkJoints> solutions;
  /// Same length as `solutions`: IkSingularity bits of each solution.
  std::vector<std::uint8_t> singularity;
  bool singular = false;  ///< some solution has a singularity bit set
  IkKind solver = IkKind::Numeric;
  std::string reason;  ///< why there is no solution; empty when status is Ok

  bool ok() const { return status == Status::Ok; }
  size_t size() const { return solutions.size(); }
};
/// "ok", "unreachable", "outside-limits", "not-found".
const char* toString(IkSolutions::Status status);

struct IkOptions {
  enum class Method {
    Auto,        ///< closed form when the geometry has one, numeric otherwise
    ClosedForm,  ///< closed form or InputError naming the arm file and the reason
    Numeric,
  };
  Method method = Method::Auto;
  int restarts = 32;              ///< numeric: starting configurations per solve (seed first)
  int max_iterations = 100;       ///< numeric: per start
  std::uint64_t seed = 20240611;  ///< numeric: every solve replays the same restart sequence
};

/// Solves the inverse kinematics of one arm model. Immutable after create(): one solver is
/// shared by every thread (solve is const and keeps no state between calls).
class IkSolver {
 public:
  /// Analyses the arm's geometry at q = 0 (joint axes and origins, base and tool transforms)
  /// and picks the algorithm. Throws InputError naming arm->source() when the arm does not
  /// have six joints, or when options.method is ClosedForm and the geometry has no closed form.
  static std::shared_ptr<const IkSolver> create(ArmModelPtr arm, const IkOptions& options = {});
  /// Why the arm has no closed-form solution, or "" when it has one.
  static std::string closedFormObstacle(const ArmModel& arm);

  ~IkSolver();
  IkSolver(const IkSolver&) = delete;
  IkSolver& operator=(const IkSolver&) = delete;

  IkKind kind() const;
  const std::string& kindName() const;  ///< toString(kind())
  /// One line on what was found: the structure and its key dimensions, or why the arm falls
  /// back to the numeric solver.
  const std::string& description() const;
  const ArmModelPtr& arm() const;

  /// Every configuration inside the joint limits that puts the tool link at `tool_world`
  /// (world frame, i.e. including the arm's base pose). Throws InputError when the pose is not
  /// finite; an unreachable pose is a normal answer.
  IkSolutions solve(const Pose& tool_world) const;
  /// Same, into `out`, reusing its storage: no heap allocation once `out` has grown.
  void solve(const Pose& tool_world, IkSolutions& out) const;
  /// Same, with a seed configuration (e.g. the current one): the numeric solver starts from it
  /// first, and at an exact singularity the free joint takes the seed's angle instead of 0.
  /// Throws InputError when the seed does not have six finite entries.
  void solve(const Pose& tool_world, const Eigen::VectorXd& seed, IkSolutions& out) const;

  struct Impl;

 private:
  explicit IkSolver(std::unique_ptr<const Impl> impl);
  std::unique_ptr<const Impl> impl_;
};

using IkSolverPtr = std::shared_ptr<const IkSolver>;

}  // namespace handey
