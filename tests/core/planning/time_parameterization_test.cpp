#include "core/planning/time_parameterization.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "core/common/error.hpp"

namespace handey {
namespace {

Eigen::VectorXd v2(double a, double b) {
  Eigen::VectorXd v(2);
  v << a, b;
  return v;
}

// Finite-difference velocities and accelerations along the timed path stay within the limits
// (with the tolerance of the differences), and the arm is at rest at each waypoint.
void expectWithinLimits(const TimedPath& p, const Eigen::VectorXd& vmax,
                        const Eigen::VectorXd& amax) {
  const double h = 1e-4;
  for (double t = h; t < p.duration() - h; t += p.duration() / 997.0) {
    const Eigen::VectorXd vel = (p.at(t + h) - p.at(t - h)) / (2 * h);
    EXPECT_TRUE(((vel.cwiseAbs() - vmax).array() <= 1e-6).all()) << "t " << t;
    const Eigen::VectorXd acc = (p.at(t + h) - 2 * p.at(t) + p.at(t - h)) / (h * h);
    // At the corners of the profile the second difference straddles two accelerations.
    EXPECT_TRUE(((acc.cwiseAbs() - amax).array() <= 1e-3 + 0.01 * amax.array()).all())
        << "t " << t << " acc " << acc.transpose();
  }
  for (double t : p.times) {
    const Eigen::VectorXd vel = (p.at(t + h) - p.at(t - h)) / (2 * h);
    EXPECT_LT(vel.cwiseAbs().maxCoeff(), 2 * amax.maxCoeff() * h + 1e-9) << "moving at " << t;
  }
}

TEST(TimeParameterization, LongSegmentIsATrapezoid) {
  const Eigen::VectorXd vmax = v2(1.0, 2.0), amax = v2(2.0, 2.0);
  // Joint 0 moves 2 rad (limits 1 rad/s, 2 rad/s^2): 1 s + 0.5 s ramp = 2.5 s; joint 1 moves
  // 1 rad and would take less.
  const TimedPath p = parameterizeTrapezoidal({v2(0, 0), v2(2, 1)}, vmax, amax);
  EXPECT_NEAR(p.duration(), 2.5, 1e-12);
  EXPECT_NEAR(p.ramp[0], 0.5, 1e-12);
  EXPECT_TRUE(p.at(0.0).isApprox(v2(0, 0)));
  EXPECT_TRUE(p.at(2.5).isApprox(v2(2, 1)));
  EXPECT_TRUE(p.at(1.25).isApprox(v2(1, 0.5), 1e-12));  // symmetric profile
  expectWithinLimits(p, vmax, amax);
}

TEST(TimeParameterization, ShortSegmentIsATriangle) {
  const Eigen::VectorXd vmax = v2(1.0, 1.0), amax = v2(1.0, 1.0);
  // 0.25 rad never reaches 1 rad/s: 2 sqrt(0.25 / 1) = 1 s.
  const TimedPath p = parameterizeTrapezoidal({v2(0, 0), v2(0.25, -0.1)}, vmax, amax);
  EXPECT_NEAR(p.duration(), 1.0, 1e-12);
  EXPECT_NEAR(p.cruise[0] * 0.25, 0.5, 1e-12);  // peak joint speed 2 d / T = 0.5 rad/s
  expectWithinLimits(p, vmax, amax);
}

TEST(TimeParameterization, SegmentsAddUpAndStillPointsTakeNoTime) {
  const Eigen::VectorXd vmax = v2(1.0, 1.0), amax = v2(4.0, 4.0);
  const std::vector<Eigen::VectorXd> path = {v2(0, 0), v2(1, 0), v2(1, 0), v2(1, 2)};
  const TimedPath p = parameterizeTrapezoidal(path, vmax, amax);
  ASSERT_EQ(p.times.size(), 4u);
  EXPECT_NEAR(p.times[1], 1.0 + 0.25, 1e-12);
  EXPECT_NEAR(p.times[2], p.times[1], 1e-12);
  EXPECT_NEAR(p.times[3] - p.times[2], 2.0 + 0.25, 1e-12);
  for (size_t k = 0; k < path.size(); ++k) EXPECT_TRUE(p.at(p.times[k]).isApprox(path[k]));
  expectWithinLimits(p, vmax, amax);
  // One waypoint: no motion at all.
  EXPECT_EQ(parameterizeTrapezoidal({v2(1, 1)}, vmax, amax).duration(), 0.0);
}

TEST(TimeParameterization, RejectsBadInput) {
  const Eigen::VectorXd vmax = v2(1.0, 1.0), amax = v2(1.0, 1.0);
  EXPECT_THROW(parameterizeTrapezoidal({}, vmax, amax), InputError);
  Eigen::VectorXd three(3);
  three << 0, 0, 0;
  EXPECT_THROW(parameterizeTrapezoidal({v2(0, 0), three}, vmax, amax), InputError);
  EXPECT_THROW(parameterizeTrapezoidal({v2(0, 0), v2(std::nan(""), 0)}, vmax, amax), InputError);
  EXPECT_THROW(parameterizeTrapezoidal({v2(0, 0), v2(1, 0)}, v2(1, 0), amax), InputError);
  EXPECT_THROW(parameterizeTrapezoidal({v2(0, 0), v2(1, 0)}, vmax, three), InputError);
}

}  // namespace
}  // namespace handey
