#include "core/task/plan_building_internal.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "core/planning/time_parameterization.hpp"

namespace handey::plan_building {

std::optional<Eigen::VectorXd> nearestBranch(const IkSolver& ik, const Pose& tool,
                                             const Eigen::VectorXd& near) {
  const IkSolutions s = ik.solve(tool);
  std::optional<Eigen::VectorXd> best;
  double best_d = std::numeric_limits<double>::infinity();
  for (const IkJoints& q : s.solutions) {
    const double d = (Eigen::VectorXd(q) - near).cwiseAbs().maxCoeff();
    if (d < best_d) {
      best_d = d;
      best = Eigen::VectorXd(q);
    }
  }
  return best;
}

std::optional<Path> toolLine(const ArmModel& arm, const IkSolver& ik, const Eigen::VectorXd& q0,
                             const Pose& target) {
  const Pose start = arm.toolPose(q0);
  const double distance = (target.translation() - start.translation()).norm();
  const double angle = rotationDistance(start, target);
  const int n = std::max(1, static_cast<int>(std::ceil(std::max(distance / 0.005, angle / 0.035))));
  const Eigen::Quaterniond qa(start.linear()), qb(target.linear());
  Path path{q0};
  Eigen::VectorXd q = q0;
  for (int i = 1; i <= n; ++i) {
    const double t = static_cast<double>(i) / n;
    Pose p = Pose::Identity();
    p.linear() = qa.slerp(t, qb).toRotationMatrix();
    p.translation() = (1.0 - t) * start.translation() + t * target.translation();
    const std::optional<Eigen::VectorXd> next = nearestBranch(ik, p, q);
    if (!next || (*next - q).cwiseAbs().maxCoeff() > 0.2) return std::nullopt;
    q = *next;
    if (i % 2 == 0 || i == n) path.push_back(q);
  }
  return path;
}

PlanOp timedMove(int step, const std::string& purpose, Path path, const std::string& planner,
                 double opening, const std::optional<HeldPart>& held,
                 std::vector<std::string> contacts, const Eigen::VectorXd& vmax,
                 const Eigen::VectorXd& amax) {
  PlanOp op;
  op.kind = PlanOp::Kind::Move;
  op.task_step = step;
  op.purpose = purpose;
  // Repeated waypoints (a sample that did not move) add nothing but a stop.
  path.erase(std::unique(path.begin(), path.end(),
                         [](const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
                           return (a - b).cwiseAbs().maxCoeff() < 1e-12;
                         }),
             path.end());
  if (path.size() == 1) path.push_back(path.front());
  op.times = parameterizeTrapezoidal(path, vmax, amax).times;
  op.path = std::move(path);
  op.planner = planner;
  op.opening = opening;
  if (held) {
    op.part = held->name;
    op.held_in_tool = held->in_tool;
  }
  op.contacts = std::move(contacts);
  return op;
}

std::optional<std::string> firstCollision(const CollisionWorld& world, const Path& path,
                                          double opening, const std::optional<HeldPart>& held,
                                          const std::vector<std::string>& ignore) {
  SegmentQuery query;
  query.ignore_bodies = ignore;
  for (std::size_t k = 0; k + 1 < path.size(); ++k) {
    const SegmentReport r = world.checkSegment(path[k], path[k + 1], opening, held, query);
    if (r.collision) {
      const auto& pair = r.report.pairs.front();
      return pair.first + " hits " + pair.second;
    }
  }
  return std::nullopt;
}

std::optional<Path> contactMove(const CollisionWorld& world, Path path, double opening,
                                const std::optional<HeldPart>& held,
                                const std::vector<std::string>& contacts, bool contact_at_end,
                                std::string* why) {
  if (contacts.empty()) {
    if (auto problem = firstCollision(world, path, opening, held)) {
      *why = *problem;
      return std::nullopt;
    }
    return path;
  }
  if (!contact_at_end) std::reverse(path.begin(), path.end());
  // Walk back from the contact end until kContactReach of travel.
  double travelled = 0.0;
  std::size_t k = path.size() - 1;
  Eigen::VectorXd split = path.front();
  while (k > 0) {
    const double step = world.displacementBound(path[k - 1], path[k], held);
    if (travelled + step >= kContactReach) {
      const double t = (kContactReach - travelled) / step;  // from path[k] towards path[k - 1]
      split = path[k] + t * (path[k - 1] - path[k]);
      break;
    }
    travelled += step;
    --k;
  }
  Path far(path.begin(), path.begin() + static_cast<long>(k));
  far.push_back(split);
  Path near{split};
  near.insert(near.end(), path.begin() + static_cast<long>(k), path.end());
  if (far.size() >= 2) {
    if (auto problem = firstCollision(world, far, opening, held)) {
      *why = *problem;
      return std::nullopt;
    }
  }
  if (auto problem = firstCollision(world, near, opening, held, contacts)) {
    *why = *problem;
    return std::nullopt;
  }
  Path out = far.size() >= 2 ? far : Path{};
  out.insert(out.end(), near.begin() + (far.size() >= 2 ? 1 : 0), near.end());
  if (!contact_at_end) std::reverse(out.begin(), out.end());
  return out;
}

}  // namespace handey::plan_building
