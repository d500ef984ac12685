#include "core/planning/motion_types.hpp"

namespace handey {

const char* toString(MotionStatus status) {
  switch (status) {
    case MotionStatus::Solved:
      return "solved";
    case MotionStatus::StartInCollision:
      return "start_in_collision";
    case MotionStatus::GoalInCollision:
      return "goal_in_collision";
    case MotionStatus::OutOfLimits:
      return "out_of_limits";
    case MotionStatus::NoPath:
      return "no_path";
    case MotionStatus::AssumptionFailed:
      return "assumption_failed";
  }
  return "unknown";
}

double jointPathLength(const std::vector<Eigen::VectorXd>& path) {
  double length = 0.0;
  for (size_t i = 1; i < path.size(); ++i) length += (path[i] - path[i - 1]).norm();
  return length;
}

}  // namespace handey
