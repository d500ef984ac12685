// Joint-space segments in the collision world: the lever arms that bound how far any point of
// the arm, the gripper and the held part moves for a joint step, and segments sampled at a
// Cartesian resolution in bisection order, for the whole model or for the self pairs that
// depend only on the joints beyond one link.

#include <algorithm>
#include <cmath>
#include <utility>

#include "core/collision/collision_world.hpp"
#include "core/collision/collision_world_internal.hpp"
#include "core/common/error.hpp"
#include "core/common/format.hpp"

namespace handey {

using detail::distanceToAxis;
using detail::Object;
using detail::sampleStraight;

void CollisionWorld::Impl::buildLeverArms() {
  const int dof = arm->dof();
  own_reach.assign(static_cast<size_t>(link_count), 0.0);
  own_axis.assign(static_cast<size_t>(dof), 0.0);
  auto pointsOfLink = [&](int k) {
    std::vector<Eigen::Vector3d> points;
    for (const LinkGeometry& lg : arm->links()[k].collision) {
      if (!lg.shape) continue;
      for (const Eigen::Vector3d& v : lg.shape->vertices()) points.push_back(lg.origin * v);
    }
    if (k == link_count - 1) {
      // The gripper at both ends of its range: distance to an axis is convex, so the corners
      // at the extreme openings bound every opening between.
      const Pose g = arm->toolOffset() * gripper.mountPose();
      for (double w : {gripper.openingMin(), gripper.openingMax()}) {
        for (int b = 0; b < 4; ++b) {
          const Pose box = g * gripper.boxPose(b, w);
          const Eigen::Vector3d h = 0.5 * gripper.boxSize(b);
          for (int c = 0; c < 8; ++c) {
            const Eigen::Vector3d corner((c & 1) ? h.x() : -h.x(), (c & 2) ? h.y() : -h.y(),
                                         (c & 4) ? h.z() : -h.z());
            points.push_back(box * corner);
          }
        }
      }
    }
    return points;
  };
  for (int k = 1; k < link_count; ++k) {
    const std::vector<Eigen::Vector3d> points = pointsOfLink(k);
    const Eigen::Vector3d& axis = arm->joints()[k - 1].axis;
    for (const Eigen::Vector3d& p : points) {
      own_reach[k] = std::max(own_reach[k], p.norm());
      own_axis[k - 1] = std::max(own_axis[k - 1], distanceToAxis(p, axis));
    }
  }
}

Eigen::VectorXd CollisionWorld::Impl::leverArms(int part_index, const Pose& in_tool) const {
  const int dof = arm->dof();
  const auto& joints = arm->joints();
  std::vector<double> reach(own_reach);
  std::vector<double> axis_dist(own_axis);
  if (part_index >= 0 && dof >= 1) {
    const Object& part = parts[part_index].object;
    const Eigen::Vector3d c = arm->toolOffset() * in_tool * part.sphere_center;
    reach[dof] = std::max(reach[dof], c.norm() + part.sphere_radius);
    axis_dist[dof - 1] =
        std::max(axis_dist[dof - 1], distanceToAxis(c, joints[dof - 1].axis) + part.sphere_radius);
  }
  // reach[k] bounds |p| (from link k's origin) of every point on links k..end; link k + 1's
  // origin sits at joints[k].origin.translation() in link k's frame.
  for (int k = dof - 1; k >= 1; --k) {
    reach[k] = std::max(reach[k], joints[k].origin.translation().norm() + reach[k + 1]);
  }
  Eigen::VectorXd r(dof);
  for (int j = 0; j < dof; ++j) {
    double value = axis_dist[j];
    if (j + 1 < dof) {
      const Eigen::Vector3d t = joints[j + 1].origin.translation();
      value = std::max(value, distanceToAxis(t, joints[j].axis) + reach[j + 2]);
    }
    r[j] = value;
  }
  return r;
}

SegmentReport CollisionWorld::checkSegment(const Eigen::VectorXd& q_a, const Eigen::VectorXd& q_b,
                                           double opening, const std::optional<HeldPart>& held,
                                           const SegmentQuery& query) const {
  impl_->checkQ(q_a, "q_a");
  impl_->checkQ(q_b, "q_b");
  HANDEY_THROW_UNLESS(std::isfinite(query.resolution) && query.resolution > 0.0, "", "resolution",
                      "must be positive, got " + shortNumber(query.resolution, 12));
  thread_local Impl::Frame frame;
  frame.bodies = bodies_.get();
  int part_index = -1;
  impl_->resolveHeld(held, part_index);
  impl_->resolveIgnored(query.ignore_bodies, frame.ignored);
  const Pose in_tool = held ? held->in_tool : Pose::Identity();
  gripper().clampOpening(opening);  // throws on NaN before any work

  const double bound = impl_->leverArms(part_index, in_tool).dot((q_b - q_a).cwiseAbs());
  return sampleStraight(q_a, q_b, bound, query, [&](const Eigen::VectorXd& q, CollisionReport& r) {
    impl_->place(q, opening, part_index, in_tool, frame);
    return impl_->checkPlaced(frame, query.self, query.environment, false, r);
  });
}

Eigen::VectorXd CollisionWorld::leverArms(const std::optional<HeldPart>& held) const {
  int part_index = -1;
  impl_->resolveHeld(held, part_index);
  return impl_->leverArms(part_index, held ? held->in_tool : Pose::Identity());
}

double CollisionWorld::displacementBound(const Eigen::VectorXd& q_a, const Eigen::VectorXd& q_b,
                                         const std::optional<HeldPart>& held) const {
  impl_->checkQ(q_a, "q_a");
  impl_->checkQ(q_b, "q_b");
  return leverArms(held).dot((q_b - q_a).cwiseAbs());
}

SegmentReport CollisionWorld::checkDistalSelfSegment(const Eigen::VectorXd& q_a,
                                                     const Eigen::VectorXd& q_b, int link,
                                                     double opening,
                                                     const std::optional<HeldPart>& held,
                                                     const SegmentQuery& query) const {
  const Impl& w = *impl_;
  w.checkQ(q_a, "q_a");
  w.checkQ(q_b, "q_b");
  HANDEY_THROW_UNLESS(link >= 0 && link < w.link_count, "", "link",
                      "link index out of range: " + std::to_string(link));
  HANDEY_THROW_UNLESS(std::isfinite(query.resolution) && query.resolution > 0.0, "", "resolution",
                      "must be positive, got " + shortNumber(query.resolution, 12));
  int part_index = -1;
  w.resolveHeld(held, part_index);
  const Pose in_tool = held ? held->in_tool : Pose::Identity();
  w.gripper.clampOpening(opening);
  // Objects whose pose relative to `link` depends only on the joints beyond it.
  auto distal = [&](int o) { return o >= w.link_count || o >= link; };
  std::vector<std::pair<int, int>> pairs;
  for (const auto& [a, b] : w.self_pairs) {
    if (distal(a) && distal(b)) pairs.emplace_back(a, b);
  }
  const int held_object = static_cast<int>(w.objects.size());
  if (part_index >= 0 && query.self) {
    for (int o : w.held_partners) {
      if (distal(o)) pairs.emplace_back(held_object, o);
    }
  }
  if (!query.self) pairs.clear();

  thread_local Impl::Frame frame;
  frame.bodies = bodies_.get();
  const double bound = w.leverArms(part_index, in_tool).dot((q_b - q_a).cwiseAbs());
  return sampleStraight(q_a, q_b, bound, query, [&](const Eigen::VectorXd& q, CollisionReport& r) {
    w.place(q, opening, part_index, in_tool, frame);
    for (const auto& [a, b] : pairs) {
      if (w.objectPairCollides(frame, a, b)) {
        r.collision = true;
        r.pairs.emplace_back(w.objectAt(frame, a).name, w.objectAt(frame, b).name);
        return true;
      }
    }
    return false;
  });
}

}  // namespace handey
