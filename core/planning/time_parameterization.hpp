#pragma once
// Timing of a joint-space path: along each straight segment every joint
// follows one trapezoidal velocity profile of the path parameter (accelerate, cruise,
// decelerate; a triangle when the segment is too short to reach the cruise speed), scaled so
// that no joint exceeds its velocity or acceleration limit. The arm comes to rest at every
// waypoint, which keeps each segment on its checked straight line.

#include <Eigen/Core>
#include <vector>

namespace handey {

struct TimedPath {
  std::vector<Eigen::VectorXd> points;  ///< the waypoints
  std::vector<double> times;            ///< arrival time at each waypoint (s), times[0] = 0
  /// Per segment k (points[k] -> points[k+1]): the path parameter's acceleration (1/s^2)
  /// and cruise speed (1/s), and the time spent accelerating (s).
  std::vector<double> accel, cruise, ramp;
  double duration() const { return times.empty() ? 0.0 : times.back(); }
  /// The configuration at time t (clamped into [0, duration]).
  Eigen::VectorXd at(double t) const;
};

/// Times the path. Throws InputError for an empty path, waypoints of different sizes or with
/// NaN, or limits of another size, not finite or not positive.
TimedPath parameterizeTrapezoidal(const std::vector<Eigen::VectorXd>& path,
                                  const Eigen::VectorXd& max_velocity,
                                  const Eigen::VectorXd& max_acceleration);

}  // namespace handey
