#include "core/perception/map_quality.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <vector>

#include "core/common/format.hpp"

namespace handey {

namespace {

// Least-squares plane through points (their mean and the normal): the residual RMS along the
// normal.
double planeResidual(const std::vector<Eigen::Vector3d>& points, Eigen::Vector3d* normal,
                     Eigen::Vector3d* centre) {
  Eigen::Vector3d& mean = *centre;
  mean.setZero();
  for (const Eigen::Vector3d& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& p : points) cov += (p - mean) * (p - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  *normal = eig.eigenvectors().col(0);
  return std::sqrt(std::max(0.0, eig.eigenvalues()(0)) / static_cast<double>(points.size()));
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid), v.end());
  return v[mid];
}

}  // namespace

NoiseEstimate estimateDepthNoise(const DepthMap& map, const NoiseOptions& options) {
  NoiseEstimate out;
  const int n = std::max(3, options.patch);
  std::vector<double> sigmas, depths;
  std::vector<Eigen::Vector3d> points;
  for (int v0 = 0; v0 + n <= map.height(); v0 += std::max(1, options.stride)) {
    for (int u0 = 0; u0 + n <= map.width(); u0 += std::max(1, options.stride)) {
      points.clear();
      for (int v = v0; v < v0 + n; ++v)
        for (int u = u0; u < u0 + n; ++u)
          if (map.valid(u, v)) points.push_back(map.pointCamera(u, v));
      if (static_cast<int>(points.size()) < n * n) continue;  // holes: an edge or a dropout
      Eigen::Vector3d normal, centre;
      const double residual = planeResidual(points, &normal, &centre);
      if (residual > options.max_residual) continue;
      // Noise along the ray shows along the normal scaled by the angle between them; a plane
      // fitted to m points takes 3 degrees of freedom.
      const double cos_view = std::abs(normal.dot(centre.normalized()));
      if (cos_view < 0.3) continue;  // grazing: the ray's noise barely shows along the normal
      const double m = static_cast<double>(points.size());
      sigmas.push_back(residual / cos_view * std::sqrt(m / (m - 3.0)));
      depths.push_back(centre.z());
    }
  }
  out.patches = static_cast<int>(sigmas.size());
  if (out.patches < options.min_patches) {
    out.note = "only " + std::to_string(out.patches) + " planar patches of " + std::to_string(n) +
               " x " + std::to_string(n) + " pixels (" + std::to_string(options.min_patches) +
               " needed)";
    return out;
  }
  // The median patch: most patches lie inside faces (the table, the parts' large faces); the
  // ones that straddle a crease were mostly left out by max_residual, the rest are the tail.
  out.sigma = median(sigmas);
  out.depth = median(depths);
  out.ok = true;
  out.note = "median residual of " + std::to_string(out.patches) + " planar patches of " +
             std::to_string(n) + " x " + std::to_string(n) + " pixels";
  return out;
}

TableCheck checkTable(const DepthMap& map, const Scene& scene, const TableCheckLimits& limits) {
  TableCheck check;
  const AxisBox& va = scene.v_area;
  if (!((va.max - va.min).array() > 0.0).all()) return check;
  const double table_z = va.min.z();
  // The map's pixels near the table (10 cm), in the world, and the plane through them.
  DepthMap near_table(map.camera());
  int kept = 0;
  for (int v = 0; v < map.height(); ++v) {
    for (int u = 0; u < map.width(); ++u) {
      if (!map.valid(u, v)) continue;
      if (std::abs(map.pointWorld(u, v).z() - table_z) > 0.1) continue;
      near_table.at(u, v) = map.at(u, v);
      ++kept;
    }
  }
  if (kept < 100) return check;
  PlaneFitOptions fit;
  fit.inlier_distance = 0.004;
  const SupportPlane plane = findSupportPlane(near_table, fit);
  if (!plane.found) return check;
  Eigen::Vector3d normal = plane.normal;
  double offset = plane.offset;
  if (normal.z() < 0.0) normal = -normal, offset = -offset;
  check.tilt = std::acos(std::clamp(normal.z(), -1.0, 1.0));
  if (check.tilt > 0.1745) return check;  // not the table
  // Its height under the V-area's middle: n . p = offset with p = (x, y, z).
  const Eigen::Vector3d mid = va.center();
  const double z = (offset - normal.x() * mid.x() - normal.y() * mid.y()) / normal.z();
  check.offset = z - table_z;
  check.seen = true;
  check.warn = std::abs(check.offset) > limits.warn_offset || check.tilt > limits.warn_tilt;
  check.refuse = std::abs(check.offset) > limits.refuse_offset || check.tilt > limits.refuse_tilt;
  if (check.warn) {
    check.message = "the table in the depth map is " +
                    shortNumber(std::abs(check.offset) * 1000.0, 3) + " mm " +
                    (check.offset > 0 ? "above" : "below") + " where the scene has it and tilted " +
                    shortNumber(check.tilt * 180.0 / 3.14159265358979323846, 3) +
                    " degrees: a depth-scale error or a moved camera (calibrate-range, "
                    "calibrate-sensor)";
  }
  return check;
}

}  // namespace handey
