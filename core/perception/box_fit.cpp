#include "core/perception/box_fit.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <random>

namespace handey {
namespace {

struct Plane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double offset = 0.0;  // normal . p = offset
  double distance(const Eigen::Vector3d& p) const { return normal.dot(p) - offset; }
};

// Least-squares plane through the points (smallest principal axis).
Plane leastSquaresPlane(const std::vector<Eigen::Vector3d>& points, const std::vector<int>& idx) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int i : idx) mean += points[i];
  mean /= static_cast<double>(idx.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (int i : idx) {
    const Eigen::Vector3d d = points[i] - mean;
    cov += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  Plane plane;
  plane.normal = eig.eigenvectors().col(0).normalized();
  plane.offset = plane.normal.dot(mean);
  return plane;
}

std::vector<int> inliersOf(const std::vector<Eigen::Vector3d>& points, const std::vector<int>& idx,
                           const Plane& plane, double tolerance) {
  std::vector<int> out;
  for (int i : idx) {
    if (std::abs(plane.distance(points[i])) <= tolerance) out.push_back(i);
  }
  return out;
}

// Seeded RANSAC over the candidates; `admissible` rejects normals (orthogonality to the faces
// found before). Returns the refitted plane and its inliers (empty when none admissible).
template <typename Admissible>
std::vector<int> ransacPlane(const std::vector<Eigen::Vector3d>& points,
                             const std::vector<int>& candidates, const BoxFitOptions& options,
                             std::mt19937_64& rng, Admissible admissible, Plane* best_plane) {
  const std::size_t n = candidates.size();
  if (n < 3) return {};
  // Scoring on a fixed subsample keeps large clouds fast without changing the answer much.
  const std::size_t stride = std::max<std::size_t>(1, n / 4000);
  std::size_t best_count = 0;
  Plane best;
  bool have = false;
  for (int it = 0; it < options.iterations; ++it) {
    const Eigen::Vector3d& a = points[candidates[rng() % n]];
    const Eigen::Vector3d& b = points[candidates[rng() % n]];
    const Eigen::Vector3d& c = points[candidates[rng() % n]];
    const Eigen::Vector3d cross = (b - a).cross(c - a);
    if (cross.norm() < 1e-9) continue;
    Plane plane;
    plane.normal = cross.normalized();
    plane.offset = plane.normal.dot(a);
    if (!admissible(plane.normal)) continue;
    std::size_t count = 0;
    for (std::size_t k = 0; k < n; k += stride) {
      if (std::abs(plane.distance(points[candidates[k]])) <= options.plane_tolerance) ++count;
    }
    if (count > best_count) best_count = count, best = plane, have = true;
  }
  if (!have) return {};
  std::vector<int> inliers = inliersOf(points, candidates, best, options.plane_tolerance);
  for (int round = 0; round < 3 && inliers.size() >= 3; ++round) {
    const Plane refit = leastSquaresPlane(points, inliers);
    if (!admissible(refit.normal)) break;
    best = refit;
    inliers = inliersOf(points, candidates, best, options.plane_tolerance);
  }
  *best_plane = best;
  return inliers;
}

double quantile(std::vector<double> values, double q) {
  if (values.empty()) return 0.0;
  const std::size_t k =
      std::min(values.size() - 1, static_cast<std::size_t>(std::floor(q * (values.size() - 1))));
  std::nth_element(values.begin(), values.begin() + k, values.end());
  return values[k];
}

}  // namespace

BoxFit fitBox(const std::vector<Eigen::Vector3d>& points, const BoxFitOptions& options) {
  BoxFit fit;
  const int n = static_cast<int>(points.size());
  if (n < 10) return fit;
  std::mt19937_64 rng(options.seed);
  const double min_count = std::max(3.0, options.min_face_fraction * n);
  const double max_dot = std::sin(options.orthogonality_tolerance);

  std::vector<int> all(n);
  for (int i = 0; i < n; ++i) all[i] = i;
  std::vector<int> remaining = all;
  std::vector<Plane> planes;
  std::vector<std::vector<int>> face_points;
  for (int face = 0; face < 3; ++face) {
    Plane plane;
    std::vector<int> inliers;
    if (face < 2) {
      auto admissible = [&](const Eigen::Vector3d& normal) {
        for (const Plane& p : planes) {
          if (std::abs(p.normal.dot(normal)) > max_dot) return false;
        }
        return true;
      };
      inliers = ransacPlane(points, remaining, options, rng, admissible, &plane);
    } else {
      // The third face's normal is fixed by the first two; only its offset is searched.
      plane.normal = planes[0].normal.cross(planes[1].normal).normalized();
      std::size_t best_count = 0;
      for (int it = 0; it < options.iterations && !remaining.empty(); ++it) {
        const double offset = plane.normal.dot(points[remaining[rng() % remaining.size()]]);
        std::size_t count = 0;
        for (int i : remaining) {
          if (std::abs(plane.normal.dot(points[i]) - offset) <= options.plane_tolerance) ++count;
        }
        if (count > best_count) best_count = count, plane.offset = offset;
      }
      if (best_count > 0) inliers = inliersOf(points, remaining, plane, options.plane_tolerance);
    }
    if (static_cast<double>(inliers.size()) < min_count) break;
    planes.push_back(plane);
    face_points.push_back(inliers);
    std::vector<int> rest;
    std::set_difference(remaining.begin(), remaining.end(), inliers.begin(), inliers.end(),
                        std::back_inserter(rest));
    remaining.swap(rest);
  }
  if (planes.empty()) return fit;

  // The nearest rotation to the found normals (completed by their cross product).
  Eigen::Matrix3d axes;
  axes.col(0) = planes[0].normal;
  if (planes.size() >= 2) {
    axes.col(1) = planes[1].normal;
  } else {
    axes.col(1) = planes[0].normal.unitOrthogonal();
  }
  axes.col(2) = planes.size() >= 3 ? planes[2].normal : axes.col(0).cross(axes.col(1));
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(axes, Eigen::ComputeFullU | Eigen::ComputeFullV);
  axes = svd.matrixU() * svd.matrixV().transpose();
  if (axes.determinant() < 0)
    axes = svd.matrixU() * Eigen::Vector3d(1, 1, -1).asDiagonal() * svd.matrixV().transpose();

  // The points the faces explain (with the orthogonalized normals) set offsets and extents.
  std::vector<int> explained;
  double sq = 0.0;
  std::vector<double> offsets(planes.size());
  for (std::size_t f = 0; f < planes.size(); ++f) {
    const Eigen::Vector3d normal = axes.col(static_cast<int>(f));
    double sum = 0.0;
    for (int i : face_points[f]) sum += normal.dot(points[i]);
    offsets[f] = sum / static_cast<double>(face_points[f].size());
  }
  for (int i = 0; i < n; ++i) {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t f = 0; f < planes.size(); ++f) {
      best = std::min(best, std::abs(axes.col(static_cast<int>(f)).dot(points[i]) - offsets[f]));
    }
    if (best <= options.plane_tolerance) explained.push_back(i), sq += best * best;
  }
  if (explained.empty()) return fit;

  Eigen::Vector3d lo, hi;
  for (int a = 0; a < 3; ++a) {
    std::vector<double> proj;
    proj.reserve(explained.size());
    for (int i : explained) proj.push_back(axes.col(a).dot(points[i]));
    lo[a] = quantile(proj, options.extent_quantile);
    hi[a] = quantile(proj, 1.0 - options.extent_quantile);
  }
  for (std::size_t f = 0; f < planes.size(); ++f) {
    const int a = static_cast<int>(f);
    // A seen face is outward when the rest of the box lies behind it; a lone face (nothing
    // behind it) faces the viewpoint.
    const double mid = 0.5 * (lo[a] + hi[a]);
    int sign;
    if (hi[a] - lo[a] > 2.0 * options.plane_tolerance) {
      sign = offsets[f] >= mid ? 1 : -1;
    } else {
      sign = axes.col(a).dot(options.viewpoint) >= offsets[f] ? 1 : -1;
    }
    if (sign > 0) {
      hi[a] = offsets[f];
    } else {
      lo[a] = offsets[f];
    }
    fit.face_axis.push_back(a);
    fit.face_sign.push_back(sign);
  }
  {
    std::vector<int> unexplained;
    std::set_difference(all.begin(), all.end(), explained.begin(), explained.end(),
                        std::back_inserter(unexplained));
    Plane other;
    const std::vector<int> inliers = ransacPlane(
        points, unexplained, options, rng, [](const Eigen::Vector3d&) { return true; }, &other);
    fit.largest_other_plane = static_cast<double>(inliers.size()) / n;
  }
  fit.ok = true;
  fit.faces = static_cast<int>(planes.size());
  fit.size = hi - lo;
  fit.pose.linear() = axes;
  fit.pose.translation() = axes * (0.5 * (lo + hi));
  fit.explained_fraction = static_cast<double>(explained.size()) / n;
  fit.rms = std::sqrt(sq / static_cast<double>(explained.size()));
  return fit;
}

}  // namespace handey
