#include "core/planning/time_parameterization.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "core/common/error.hpp"

namespace handey {

TimedPath parameterizeTrapezoidal(const std::vector<Eigen::VectorXd>& path,
                                  const Eigen::VectorXd& max_velocity,
                                  const Eigen::VectorXd& max_acceleration) {
  HANDEY_THROW_UNLESS(!path.empty(), "", "path", "the path has no waypoint");
  const Eigen::Index n = path.front().size();
  HANDEY_THROW_UNLESS(max_velocity.size() == n && max_acceleration.size() == n, "", "limits",
                      "velocity and acceleration limits need " + std::to_string(n) + " entries");
  HANDEY_THROW_UNLESS(max_velocity.allFinite() && (max_velocity.array() > 0).all(), "",
                      "max_velocity", "every limit must be finite and > 0");
  HANDEY_THROW_UNLESS(max_acceleration.allFinite() && (max_acceleration.array() > 0).all(), "",
                      "max_acceleration", "every limit must be finite and > 0");
  for (size_t k = 0; k < path.size(); ++k) {
    HANDEY_THROW_UNLESS(path[k].size() == n && path[k].allFinite(), "",
                        "path[" + std::to_string(k) + "]",
                        "must have " + std::to_string(n) + " finite entries");
  }
  TimedPath out;
  out.points = path;
  out.times.push_back(0.0);
  for (size_t k = 0; k + 1 < path.size(); ++k) {
    const Eigen::VectorXd d = (path[k + 1] - path[k]).cwiseAbs();
    // The path parameter s in [0, 1] moves joint j by s d_j: its limits are the tightest of
    // v_j / d_j and a_j / d_j over the joints that move.
    double v = std::numeric_limits<double>::infinity(), a = v;
    for (Eigen::Index j = 0; j < n; ++j) {
      if (d[j] <= 0.0) continue;
      v = std::min(v, max_velocity[j] / d[j]);
      a = std::min(a, max_acceleration[j] / d[j]);
    }
    double duration = 0.0, ramp = 0.0, cruise = 0.0;
    if (std::isfinite(v)) {
      if (v * v / a <= 1.0) {  // reaches the cruise speed
        ramp = v / a;
        cruise = v;
        duration = 1.0 / v + v / a;
      } else {  // a triangle: half the way accelerating
        ramp = std::sqrt(1.0 / a);
        cruise = a * ramp;
        duration = 2.0 * ramp;
      }
    } else {
      a = 0.0;  // a segment that does not move takes no time
    }
    out.accel.push_back(a);
    out.cruise.push_back(cruise);
    out.ramp.push_back(ramp);
    out.times.push_back(out.times.back() + duration);
  }
  return out;
}

Eigen::VectorXd TimedPath::at(double t) const {
  if (points.size() == 1 || t <= 0.0) return points.front();
  if (t >= duration()) return points.back();
  const size_t k =
      static_cast<size_t>(std::upper_bound(times.begin(), times.end(), t) - times.begin() - 1);
  const double local = t - times[k];
  const double total = times[k + 1] - times[k];
  if (total <= 0.0) return points[k + 1];
  const double a = accel[k], r = ramp[k], v = cruise[k];
  double s;
  if (local < r) {
    s = 0.5 * a * local * local;
  } else if (local <= total - r) {
    s = 0.5 * a * r * r + v * (local - r);
  } else {
    const double left = total - local;
    s = 1.0 - 0.5 * a * left * left;
  }
  s = std::clamp(s, 0.0, 1.0);
  return points[k] + s * (points[k + 1] - points[k]);
}

}  // namespace handey
