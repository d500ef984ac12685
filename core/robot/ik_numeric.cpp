// Numeric inverse kinematics for six-joint arms without a closed form: damped least squares
// from the seed and from seeded random starts inside the joint limits; the distinct
// converged configurations are the answer. Not complete: a branch no start falls into is
// missed, which the reason of an empty answer says.

#include <Eigen/SVD>
#include <random>
#include <string>

#include "core/robot/ik_internal.hpp"

namespace handey::ik_detail {
namespace {

constexpr double kConverged = 1e-13;  // residual (m, rad) at which a start has converged
constexpr double kAccept = 1e-10;     // residual a start must reach to count as a solution
constexpr double kSameBranch = 1e-6;  // rad: two solutions closer than this are one
constexpr int kMaxBranches = 16;      // a 6R arm has at most 16

bool sameBranch(const IkJoints& a, const IkJoints& b) {
  for (int i = 0; i < 6; ++i) {
    if (std::abs(wrapAngle(a[i] - b[i])) > kSameBranch) return false;
  }
  return true;
}

struct NumericSolver : IkSolver::Impl {
  int restarts = 32;
  int max_iterations = 100;
  std::uint64_t seed = 0;

  void solve(const Pose& target, const IkJoints* start, IkSolutions& out) const override {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    IkJoints found[kMaxBranches];
    int n_found = 0;
    for (int r = 0; r < restarts && n_found < kMaxBranches; ++r) {
      IkJoints q;
      if (r == 0 && start) {
        q = *start;
      } else {
        for (int i = 0; i < 6; ++i) {
          const Axis& a = chain.axes[static_cast<size_t>(i)];
          const double lo = std::max(a.lower, -M_PI);
          const double hi = std::min(a.upper, M_PI);
          q[i] = lo < hi ? lo + (hi - lo) * unit(rng) : a.lower;
        }
      }
      if (refine(chain, target, q, max_iterations, kConverged) > kAccept) continue;
      bool known = false;
      for (int k = 0; k < n_found && !known; ++k) known = sameBranch(found[k], q);
      if (!known) found[n_found++] = q;
    }
    for (int k = 0; k < n_found; ++k) {
      Pose tool;
      Matrix6d jac;
      chain.forwardJacobian(found[k], tool, jac);
      const double sigma_min = Eigen::JacobiSVD<Matrix6d>(jac).singularValues()[5];
      appendWithinLimits(chain, found[k], sigma_min < 1e-6 ? kIkJacobianSingular : kIkRegular, out);
    }
    finish(out, n_found, IkSolutions::Status::NotFound,
           "the numeric solver found no configuration from its seeded starts (it is not "
           "complete: the pose may still be reachable)");
  }
};

}  // namespace

std::unique_ptr<IkSolver::Impl> makeNumeric(const Chain& chain, const IkOptions& options) {
  auto s = std::make_unique<NumericSolver>();
  s->chain = chain;
  s->restarts = options.restarts;
  s->max_iterations = options.max_iterations;
  s->seed = options.seed;
  s->kind = IkKind::Numeric;
  s->description = "damped least squares from " + std::to_string(options.restarts) +
                   " seeded starts (seed " + std::to_string(options.seed) +
                   "); distinct solutions found, not guaranteed complete";
  return s;
}

}  // namespace handey::ik_detail
