#pragma once
// A check of planned paths shared by the motion tests, independent of the planners' own checks.

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <vector>

#include "core/collision/collision_world.hpp"
#include "core/planning/motion_types.hpp"

namespace handey::test {

/// Every segment cut so that no point of the arm, gripper and held part moves more than 1 mm
/// between samples (the world's displacement bound), every sample checked with the request's
/// opening, held part and ignored bodies, and inside the joint limits; the path runs from the
/// request's start to its goal.
inline void expectDenselyFree(const CollisionWorld& world, const MotionRequest& request,
                              const std::vector<Eigen::VectorXd>& path) {
  ASSERT_GE(path.size(), 2u);
  EXPECT_TRUE(path.front().isApprox(request.start, 1e-9));
  EXPECT_TRUE(path.back().isApprox(request.goal, 1e-9));
  CollisionQuery query;
  query.ignore_bodies = request.ignore_bodies;
  for (size_t k = 0; k + 1 < path.size(); ++k) {
    const double bound = world.displacementBound(path[k], path[k + 1], request.held);
    const int n = std::max(1, static_cast<int>(std::ceil(bound / 0.001)));
    for (int i = 0; i <= n; ++i) {
      const Eigen::VectorXd q = path[k] + (path[k + 1] - path[k]) * (static_cast<double>(i) / n);
      ASSERT_TRUE(world.arm().withinLimits(q, 1e-9)) << "segment " << k;
      const CollisionReport r = world.check(q, request.opening, request.held, query);
      ASSERT_FALSE(r.collision) << "segment " << k << " sample " << i << "/" << n << ": "
                                << r.pairs.front().first << " / " << r.pairs.front().second;
    }
  }
}

}  // namespace handey::test
