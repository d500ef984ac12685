#include "core/perception/calibration.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <string>

#include "core/common/error.hpp"

namespace handey {
namespace {

const char* const kRangeFunction = "calibrateRange";
const char* const kSensorFunction = "calibrateSensor";

// Length of the pixel's ray direction scaled to unit depth: range = depth * this.
double rangePerDepth(const CameraModel& camera, int u, int v) {
  return camera.unproject(u, v, 1.0).norm();
}

}  // namespace

double RangeCalibration::correct(double measured_range) const {
  const double q = measured_range / (1.0 + scale_error) - mid;
  // k x^2 + x - q = 0 with x = r - mid; this form of the root is stable as k -> 0.
  const double disc = 1.0 + 4.0 * nonlinearity * q;
  if (disc <= 0.0) return mid - 0.5 / nonlinearity;  // beyond the model's turning point
  return mid + 2.0 * q / (1.0 + std::sqrt(disc));
}

RangeCalibration calibrateRange(const std::vector<DepthMap>& maps,
                                const std::vector<Eigen::Hyperplane<double, 3>>& planes_world) {
  HANDEY_THROW_UNLESS(maps.size() >= 2, "", kRangeFunction,
                      "need at least two maps, got " + std::to_string(maps.size()));
  HANDEY_THROW_UNLESS(
      planes_world.size() == maps.size(), "", kRangeFunction,
      std::to_string(maps.size()) + " maps but " + std::to_string(planes_world.size()) + " planes");
  const CameraModel& first = maps.front().camera();
  RangeCalibration result;
  result.mid = 0.5 * (first.min_range + first.max_range);

  std::vector<std::pair<double, double>> samples;  // (true range, measured range)
  for (size_t i = 0; i < maps.size(); ++i) {
    const DepthMap& map = maps[i];
    const CameraModel& camera = map.camera();
    const std::string field = "maps[" + std::to_string(i) + "]";
    HANDEY_THROW_UNLESS(camera.width == first.width && camera.height == first.height, "", field,
                        "size " + std::to_string(camera.width) + "x" +
                            std::to_string(camera.height) + " differs from maps[0] " +
                            std::to_string(first.width) + "x" + std::to_string(first.height));
    HANDEY_THROW_UNLESS(
        static_cast<int>(map.data().size()) == camera.width * camera.height, "", field,
        "holds " + std::to_string(map.data().size()) + " depths for a " +
            std::to_string(camera.width) + "x" + std::to_string(camera.height) + " camera");
    HANDEY_THROW_UNLESS(0.5 * (camera.min_range + camera.max_range) == result.mid, "", field,
                        "range window differs from that of maps[0]");
    HANDEY_THROW_UNLESS(isFinite(camera.pose), "", field, "camera pose is not finite");
    Eigen::Vector3d normal = planes_world[i].normal();
    const double offset = planes_world[i].offset();
    const double norm = normal.norm();
    HANDEY_THROW_UNLESS(std::isfinite(norm) && norm > 0.0 && std::isfinite(offset), "",
                        "planes_world[" + std::to_string(i) + "]",
                        "normal must be finite and non-zero, offset finite");
    normal /= norm;
    const Eigen::Vector3d origin = camera.pose.translation();
    const double origin_distance = normal.dot(origin) + offset / norm;
    int used = 0;
    for (int v = 0; v < camera.height; ++v) {
      for (int u = 0; u < camera.width; ++u) {
        const double depth = map.at(u, v);
        if (!(depth > 0.0) || !std::isfinite(depth)) continue;
        const Eigen::Vector3d ray = camera.unproject(u, v, 1.0);
        const double length = ray.norm();
        const double cosine = normal.dot(camera.pose.linear() * ray) / length;
        const double range = -origin_distance / cosine;
        // A ray (nearly) parallel to the plane or meeting it behind the sensor cannot have
        // seen it: such a return is of something else.
        if (!(std::abs(cosine) > 1e-6) || !(range > 0.0)) continue;
        const double measured = depth * length;
        samples.emplace_back(range, measured);
        ++used;
      }
    }
    HANDEY_THROW_UNLESS(used > 0, "", field, "no valid pixel sees the plane");
  }
  // r_meas = a r + b (r - mid)^2 with a = 1 + s, b = (1 + s) k is linear in (a, b). Pixels
  // that saw something other than the plane (a fixture, a mixed pixel at its border) are
  // outliers: refit without those beyond 4 robust sigmas (1.4826 x median absolute
  // residual) until the set is stable.
  std::vector<char> inlier(samples.size(), 1);
  Eigen::Matrix2d ata;
  Eigen::Vector2d atm, ab;
  double mm = 0.0;
  for (int round = 0; round < 5; ++round) {
    ata.setZero();
    atm.setZero();
    mm = 0.0;
    for (size_t k = 0; k < samples.size(); ++k) {
      if (!inlier[k]) continue;
      const auto [range, measured] = samples[k];
      const double x = range - result.mid;
      const Eigen::Vector2d row(range, x * x);
      ata += row * row.transpose();
      atm += row * measured;
      mm += measured * measured;
    }
    HANDEY_THROW_UNLESS(std::abs(ata.determinant()) > 1e-12 * ata.squaredNorm(), "", kRangeFunction,
                        "the maps' ranges do not vary enough to fit k and s");
    ab = ata.ldlt().solve(atm);
    std::vector<double> residuals(samples.size());
    std::vector<double> abs_inliers;
    for (size_t k = 0; k < samples.size(); ++k) {
      const auto [range, measured] = samples[k];
      const double x = range - result.mid;
      residuals[k] = measured - (ab(0) * range + ab(1) * x * x);
      if (inlier[k]) abs_inliers.push_back(std::abs(residuals[k]));
    }
    std::nth_element(abs_inliers.begin(), abs_inliers.begin() + abs_inliers.size() / 2,
                     abs_inliers.end());
    const double sigma = 1.4826 * abs_inliers[abs_inliers.size() / 2];
    const double limit = std::max(4.0 * sigma, 1e-6);
    bool changed = false;
    for (size_t k = 0; k < samples.size(); ++k) {
      const char keep = std::abs(residuals[k]) <= limit ? 1 : 0;
      changed = changed || keep != inlier[k];
      inlier[k] = keep;
    }
    if (!changed) break;
  }
  const double a = ab(0), b = ab(1);
  HANDEY_THROW_UNLESS(a > 0.0 && std::isfinite(a) && std::isfinite(b), "", kRangeFunction,
                      "fit gives a non-positive scale " + std::to_string(a));
  result.scale_error = a - 1.0;
  result.nonlinearity = b / a;
  int n = 0;
  double sum_before = 0.0, sum_after = 0.0;
  for (size_t k = 0; k < samples.size(); ++k) {
    if (!inlier[k]) continue;
    const auto [range, measured] = samples[k];
    sum_before += (measured - range) * (measured - range);
    const double e = result.correct(measured) - range;
    sum_after += e * e;
    ++n;
  }
  result.samples = n;
  result.outliers = static_cast<int>(samples.size()) - n;
  result.rms_before = std::sqrt(sum_before / n);
  result.rms_after = std::sqrt(sum_after / n);

  // Standard errors: covariance of (a, b) is sigma^2 (A^T A)^-1; k = b / a by the delta method.
  if (n > 2) {
    const double ssr = std::max(0.0, mm - 2.0 * ab.dot(atm) + ab.dot(ata * ab));
    const Eigen::Matrix2d cov = (ssr / (n - 2)) * ata.inverse();
    result.scale_error_sigma = std::sqrt(std::max(0.0, cov(0, 0)));
    const Eigen::Vector2d grad(-b / (a * a), 1.0 / a);
    result.nonlinearity_sigma = std::sqrt(std::max(0.0, grad.dot(cov * grad)));
  }
  return result;
}

void applyRangeCalibration(DepthMap& map, const RangeCalibration& calibration) {
  const CameraModel& camera = map.camera();
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      float& depth = map.at(u, v);
      if (!(depth > 0.0f)) continue;
      const double length = rangePerDepth(camera, u, v);
      const double corrected = calibration.correct(depth * length) / length;
      depth = corrected > 0.0 ? static_cast<float>(corrected) : 0.0f;
    }
  }
}

SensorCalibration calibrateSensor(const std::vector<Eigen::Vector3d>& target_in_camera,
                                  const std::vector<Eigen::Vector3d>& target_in_world) {
  const size_t n = target_in_camera.size();
  HANDEY_THROW_UNLESS(n == target_in_world.size(), "", kSensorFunction,
                      std::to_string(n) + " camera points but " +
                          std::to_string(target_in_world.size()) + " world points");
  HANDEY_THROW_UNLESS(n >= 4, "", kSensorFunction,
                      "need at least 4 target positions, got " + std::to_string(n));
  Eigen::Matrix3Xd src(3, n), dst(3, n);
  for (size_t i = 0; i < n; ++i) {
    HANDEY_THROW_UNLESS(target_in_camera[i].allFinite(), "", kSensorFunction,
                        "target_in_camera[" + std::to_string(i) + "] is not finite");
    HANDEY_THROW_UNLESS(target_in_world[i].allFinite(), "", kSensorFunction,
                        "target_in_world[" + std::to_string(i) + "] is not finite");
    src.col(i) = target_in_camera[i];
    dst.col(i) = target_in_world[i];
  }
  // Collinear points leave the rotation about their line free.
  for (const auto* points : {&src, &dst}) {
    const Eigen::Matrix3Xd centred = points->colwise() - points->rowwise().mean();
    const Eigen::Vector3d sv = Eigen::JacobiSVD<Eigen::Matrix3Xd>(centred).singularValues();
    HANDEY_THROW_UNLESS(sv(0) > 1e-9 && sv(1) > 1e-6 * sv(0), "", kSensorFunction,
                        std::string(points == &src ? "target_in_camera" : "target_in_world") +
                            " points are collinear or coincident");
  }
  SensorCalibration result;
  result.camera_in_world.matrix() = Eigen::umeyama(src, dst, false);
  result.points = static_cast<int>(n);
  double sum = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const double e = (result.camera_in_world * target_in_camera[i] - target_in_world[i]).norm();
    sum += e * e;
    result.max_residual = std::max(result.max_residual, e);
  }
  result.rms = std::sqrt(sum / static_cast<double>(n));
  return result;
}

}  // namespace handey
