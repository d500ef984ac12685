#pragma once
// Oriented bounding boxes for the collision world's broad phase: fitting, the separating-axis
// test (Gottschalk et al., "OBBTree", 1996) and a distance lower bound from the same axes.
// Header-only: the collision world's broad phase and the grasp and 3+3 planners' quick
// rejections inline them.

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace handey {

struct Obb {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  ///< columns: the box axes
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Vector3d half = Eigen::Vector3d::Zero();  ///< half sizes along the axes
};

inline Obb transformObb(const Eigen::Isometry3d& pose, const Obb& box) {
  return {pose.linear() * box.rotation, pose * box.center, box.half};
}

namespace obb_detail {
inline Obb fitInFrame(const std::vector<Eigen::Vector3d>& points, const Eigen::Matrix3d& axes) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (const Eigen::Vector3d& p : points) {
    const Eigen::Vector3d local = axes.transpose() * p;
    lo = lo.cwiseMin(local);
    hi = hi.cwiseMax(local);
  }
  Obb box;
  box.rotation = axes;
  box.center = axes * (0.5 * (lo + hi));
  box.half = 0.5 * (hi - lo);
  return box;
}
}  // namespace obb_detail

/// The smaller (by volume) of the axis-aligned box and the principal-axes box of the points.
inline Obb fitObb(const std::vector<Eigen::Vector3d>& points) {
  if (points.empty()) return Obb{};
  Obb best = obb_detail::fitInFrame(points, Eigen::Matrix3d::Identity());
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& p : points) covariance += (p - mean) * (p - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(covariance);
  if (solver.info() == Eigen::Success) {
    Eigen::Matrix3d axes = solver.eigenvectors();
    if (axes.determinant() < 0) axes.col(2) = -axes.col(2);
    const Obb pca = obb_detail::fitInFrame(points, axes);
    if (pca.half.prod() < best.half.prod()) best = pca;
  }
  return best;
}

/// Largest gap between the projections of the boxes over the 15 separating axes: positive
/// when they are disjoint, and then a lower bound on their distance.
inline double obbGap(const Obb& a, const Obb& b) {
  constexpr double kParallel = 1e-9;  // guards the cross axes of nearly parallel edges
  const Eigen::Matrix3d r = a.rotation.transpose() * b.rotation;
  const Eigen::Vector3d t = a.rotation.transpose() * (b.center - a.center);
  const Eigen::Matrix3d abs_r = r.cwiseAbs().array() + kParallel;
  double gap = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < 3; ++i) {
    gap = std::max(gap, std::abs(t[i]) - a.half[i] - abs_r.row(i).dot(b.half));
  }
  for (int j = 0; j < 3; ++j) {
    gap = std::max(gap, std::abs(t.dot(r.col(j))) - abs_r.col(j).dot(a.half) - b.half[j]);
  }
  for (int i = 0; i < 3; ++i) {
    const int i1 = (i + 1) % 3, i2 = (i + 2) % 3;
    for (int j = 0; j < 3; ++j) {
      const int j1 = (j + 1) % 3, j2 = (j + 2) % 3;
      const double norm = std::sqrt(std::max(0.0, 1.0 - r(i, j) * r(i, j)));
      if (norm < 1e-6) continue;  // parallel edges: the face axes already cover this case
      const double ra = a.half[i1] * abs_r(i2, j) + a.half[i2] * abs_r(i1, j);
      const double rb = b.half[j1] * abs_r(i, j2) + b.half[j2] * abs_r(i, j1);
      const double proj = std::abs(t[i2] * r(i1, j) - t[i1] * r(i2, j));
      gap = std::max(gap, (proj - ra - rb) / norm);
    }
  }
  return gap;
}

/// Separating-axis test with early exit; true when some axis separates the boxes.
inline bool obbDisjoint(const Obb& a, const Obb& b) {
  constexpr double kParallel = 1e-9;
  const Eigen::Matrix3d r = a.rotation.transpose() * b.rotation;
  const Eigen::Vector3d t = a.rotation.transpose() * (b.center - a.center);
  const Eigen::Matrix3d abs_r = r.cwiseAbs().array() + kParallel;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(t[i]) > a.half[i] + abs_r.row(i).dot(b.half)) return true;
  }
  for (int j = 0; j < 3; ++j) {
    if (std::abs(t.dot(r.col(j))) > abs_r.col(j).dot(a.half) + b.half[j]) return true;
  }
  for (int i = 0; i < 3; ++i) {
    const int i1 = (i + 1) % 3, i2 = (i + 2) % 3;
    for (int j = 0; j < 3; ++j) {
      const int j1 = (j + 1) % 3, j2 = (j + 2) % 3;
      const double ra = a.half[i1] * abs_r(i2, j) + a.half[i2] * abs_r(i1, j);
      const double rb = b.half[j1] * abs_r(i, j2) + b.half[j2] * abs_r(i, j1);
      if (std::abs(t[i2] * r(i1, j) - t[i1] * r(i2, j)) > ra + rb) return true;
    }
  }
  return false;
}

inline bool obbContains(const Obb& box, const Eigen::Vector3d& p) {
  const Eigen::Vector3d local = box.rotation.transpose() * (p - box.center);
  return (local.cwiseAbs().array() <= box.half.array() * (1 + 1e-12) + 1e-12).all();
}

}  // namespace handey
