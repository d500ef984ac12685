#include "core/task/plan_building_internal.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <utility>

#include "core/collision/mesh_collision.hpp"
#include "core/planning/time_parameterization.hpp"
#include "core/task/contact_rule.hpp"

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

std::optional<Path> contactMove(const CollisionWorld& world, const Scene& scene, Path path,
                                double opening, const std::optional<HeldPart>& held,
                                const std::vector<std::string>& contacts, bool contact_at_end,
                                std::string* why, bool end_window) {
  if (contacts.empty() || !held) {
    if (auto problem = firstCollision(world, path, opening, held)) {
      *why = *problem;
      return std::nullopt;
    }
    return path;
  }
  // Every sample at the collision module's resolution, by the contact rule.
  constexpr double kResolution = 0.005;
  const std::size_t n = path.size();
  std::vector<double> along(n, 0.0);
  for (std::size_t k = 0; k + 1 < n; ++k) {
    along[k + 1] = along[k] + world.displacementBound(path[k], path[k + 1], held);
  }
  const double total = along.back();
  CollisionQuery query;
  query.all_pairs = true;
  for (std::size_t k = 0; k + 1 < n; ++k) {
    const double length = along[k + 1] - along[k];
    const int steps = std::max(1, static_cast<int>(std::ceil(length / kResolution)));
    for (int i = (k == 0 ? 0 : 1); i <= steps; ++i) {
      const double t = static_cast<double>(i) / steps;
      const Eigen::VectorXd q = path[k] + t * (path[k + 1] - path[k]);
      const CollisionReport r = world.check(q, opening, held, query);
      if (!r.collision) continue;
      const double s = along[k] + t * length;
      const bool in_window = end_window && (contact_at_end ? s >= total - kContactReach - 1e-12
                                                           : s <= kContactReach + 1e-12);
      const Pose part = world.arm().toolPose(q) * held->in_tool;
      const auto violations =
          contactViolations(r, scene, &*held, part, contacts, kContactTolerance, in_window);
      if (violations.empty()) continue;
      const auto& [a, b] = violations.front();
      *why = a + " hits " + b;
      const bool contact =
          std::find(contacts.begin(), contacts.end(), b) != contacts.end() && a == held->name;
      if (contact) {
        char text[96];
        std::snprintf(text, sizeof text, " (%.2f mm deep, more than the %.1f mm a touch may be)",
                      1000.0 * contactDepth(scene, a, part, b), 1000.0 * kContactTolerance);
        *why += text;
      }
      return std::nullopt;
    }
  }
  return path;
}

double descentHeight(const Scene& scene, const std::string& part, const Pose& target,
                     const std::vector<std::string>& contacts, double pre_distance) {
  const Body* body = scene.findBody(part);
  if (body == nullptr || !body->geometry) return pre_distance;
  std::vector<const Body*> others;
  for (const std::string& name : contacts) {
    const Body* b = scene.findBody(name);
    if (b != nullptr && b->geometry) others.push_back(b);
  }
  // The part at the top of its descent, moved kAboveClearance down and sideways: none of those
  // may meet what it will touch (a part over a channel it fits is not flush with its walls'
  // top). Beyond 0.3 m (a wall taller than that), the usual pre-distance.
  const double m = kAboveClearance;
  const Eigen::Vector3d shifts[] = {{0, 0, -m}, {m, 0, -m}, {-m, 0, -m}, {0, m, -m}, {0, -m, -m}};
  for (double height = pre_distance; height < 0.3; height += 0.005) {
    const bool meets = std::any_of(others.begin(), others.end(), [&](const Body* b) {
      return std::any_of(std::begin(shifts), std::end(shifts), [&](const Eigen::Vector3d& d) {
        Pose probe = target;
        probe.translation() += d + Eigen::Vector3d(0.0, 0.0, height);
        return meshesCollide(*body->geometry, probe, *b->geometry, b->pose);
      });
    });
    if (!meets) return height;
  }
  return pre_distance;
}

}  // namespace handey::plan_building
